// A shared object that is not a mimic plugin.
extern "C" int SomethingElse() { return 42; }
