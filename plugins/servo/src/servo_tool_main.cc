// mimic_servo: setting up a servo arm before mimic drives it.
//   mimic_servo scan      --family F --port P [--baud B] [--max-id N]  which ids answer, which
//   models mimic_servo set-id    --family F --port P --from ID --to ID [--baud-to BPS]
//                                                  renumber one servo (alone on the bus), and its
//                                                  baud
//   mimic_servo calibrate --arm so101|koch --port P --out FILE   the guided calibration
//       [--ids 1,2,..] [--models m,..] [--joints a,b,..] [--gripper NAME] [--baud B]
#include <mimic/error.h>
#include <poll.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include "calibration.h"
#include "list_arg.h"
#include "servo_arm.h"
#include "servo_bus.h"

namespace {

using namespace mimic::servo;

int Usage() {
  std::fprintf(
      stderr,
      "usage: mimic_servo scan --family feetech|dynamixel --port PORT [--baud BPS] [--max-id N]\n"
      "                        [--timeout-ms MS]\n"
      "       mimic_servo set-id --family F --port PORT --from ID --to ID [--baud BPS] [--baud-to "
      "BPS]\n"
      "       mimic_servo calibrate --arm so101|koch --port PORT --out FILE [--baud BPS]\n"
      "                 [--ids 1,2,...] [--models M,...] [--joints NAME,...] [--gripper NAME]\n");
  return 2;
}

// The person at the arm, on the terminal: Enter ends a step.
class TerminalUi : public CalibrationUi {
 public:
  void Say(const std::string& text) override {
    std::printf("\n%s\n", text.c_str()), std::fflush(stdout);
  }
  bool WaitForUser(const std::function<void()>& sample) override {
    for (;;) {
      sample();
      pollfd p{STDIN_FILENO, POLLIN, 0};
      if (::poll(&p, 1, 20) > 0) {
        std::string line;
        return static_cast<bool>(std::getline(std::cin, line));
      }
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return Usage();
  const std::string verb = argv[1];
  std::map<std::string, std::string> o;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (std::string(argv[i]).rfind("--", 0) != 0) return Usage();
    o[argv[i] + 2] = argv[i + 1];
  }
  if ((argc - 2) % 2 != 0 || o["port"].empty()) return Usage();
  const int baud = o.count("baud") ? std::atoi(o["baud"].c_str()) : 1000000;
  try {
    if (verb == "scan" || verb == "set-id") {
      const Family* f = FindFamily(o["family"]);
      if (f == nullptr) return Usage();
      // A servo answers within a millisecond; the margin is for a busy computer.
      const int timeout_ms = o.count("timeout-ms") ? std::atoi(o["timeout-ms"].c_str()) : 30;
      ServoBus bus(*f, o["port"], baud, std::chrono::milliseconds(timeout_ms));
      bus.Open();
      if (verb == "scan") {
        int found = 0;
        const int max_id = o.count("max-id") ? std::atoi(o["max-id"].c_str()) : f->max_id;
        for (int id = 0; id <= max_id; ++id) {
          uint16_t model = 0;
          const BusResult r = bus.Ping(static_cast<uint8_t>(id), &model);
          if (r.code == BusResult::Code::kTimeout) continue;
          if (r.code == BusResult::Code::kClosed) throw mimic::Error(r.message);
          ++found;
          std::printf("id %3d  %s%s%s\n", id, f->ModelName(model).c_str(), r.ok() ? "" : "  ",
                      r.ok() ? "" : r.message.c_str());
        }
        std::printf("%d servo(s) answered on %s at %d baud%s\n", found, o["port"].c_str(), baud,
                    bus.low_latency() ? " (low-latency mode on)" : "");
        return found > 0 ? 0 : 1;
      }
      const int from = std::atoi(o["from"].c_str()), to = std::atoi(o["to"].c_str());
      if (to < 0 || to > f->max_id) {
        throw mimic::Error("--to " + std::to_string(to) + ": " + f->name + " ids are 0.." + std::to_string(f->max_id));
      }
      uint16_t model = 0;
      BusResult r = bus.Ping(static_cast<uint8_t>(to), &model);
      if (r.code != BusResult::Code::kTimeout) {
        throw mimic::Error(o["port"] + ": servo " + std::to_string(to) +
                           " already answers; give each servo its own id");
      }
      r = bus.Ping(static_cast<uint8_t>(from), &model);
      if (!r.ok()) throw mimic::Error(r.message);
      const auto id8 = static_cast<uint8_t>(from);
      r = bus.Write(id8, f->torque_enable, {0});
      if (r.ok() && f->lock.size > 0) r = bus.Write(id8, f->lock, {0});
      if (r.ok()) {
        r = bus.Write(id8, f->id, {static_cast<uint8_t>(to)});
        if (r.code == BusResult::Code::kWrongId && r.from_id == to) r = {};  // answered as `to`
      }
      int baud_to = -1;
      if (r.ok() && o.count("baud-to")) {
        baud_to = f->BaudValue(std::atoi(o["baud-to"].c_str()));
        if (baud_to < 0)
          throw mimic::Error("--baud-to " + o["baud-to"] + ": not a " + f->name + " baud rate");
        // The servo answers this write at the old speed, then listens at the new one.
        r = bus.Write(static_cast<uint8_t>(to), f->baud, {static_cast<uint8_t>(baud_to)});
      }
      if (!r.ok()) throw mimic::Error(r.message);
      if (f->lock.size > 0) {  // lock the EEPROM again, at the servo's new speed
        bus.Close();
        ServoBus after(*f, o["port"], baud_to < 0 ? baud : std::atoi(o["baud-to"].c_str()),
                       std::chrono::milliseconds(50));
        after.Open();
        r = after.Write(static_cast<uint8_t>(to), f->lock, {1});
        if (!r.ok()) throw mimic::Error(r.message);
      }
      std::printf("servo %d (%s) is now servo %d%s\n", from, f->ModelName(model).c_str(), to,
                  baud_to < 0 ? "" : (" at " + o["baud-to"] + " baud").c_str());
      return 0;
    }
    if (verb == "calibrate") {
      const std::string arm = o["arm"];
      if (arm != "so101" && arm != "koch") return Usage();
      if (o["out"].empty()) return Usage();
      const ArmPreset& preset = arm == "so101" ? So101Preset() : KochPreset();
      ArmLayout layout;
      layout.joints = o.count("joints") ? mimic::servo::SplitList(o["joints"]) : preset.joints;
      layout.models = o.count("models") ? mimic::servo::SplitList(o["models"]) : preset.models;
      layout.gripper = o.count("gripper") ? o["gripper"] : "gripper";
      if (o.count("ids")) {
        for (const std::string& s : mimic::servo::SplitList(o["ids"]))
          layout.ids.push_back(static_cast<uint8_t>(std::atoi(s.c_str())));
      } else {
        for (double id : preset.ids) layout.ids.push_back(static_cast<uint8_t>(id));
      }
      if (layout.models.size() == 1) layout.models.assign(layout.ids.size(), layout.models[0]);
      if (layout.joints.size() != layout.ids.size() || layout.models.size() != layout.ids.size()) {
        throw mimic::Error("--ids, --models and --joints must name as many servos");
      }
      ServoBus bus(*preset.family, o["port"], baud, std::chrono::milliseconds(20));
      bus.Open();
      TerminalUi ui;
      const Calibration c = RunCalibration(bus, layout, ui);
      SaveCalibration(o["out"], c);
      for (const JointCalibration& j : c.joints) {
        std::printf("  %-14s servo %d  zero %d  range [%d, %d] ticks  direction %+d\n",
                    j.name.c_str(), j.id, j.zero, j.min, j.max, j.direction);
      }
      std::printf("wrote %s; set `calibration: %s` in the arm's parameters\n", o["out"].c_str(),
                  o["out"].c_str());
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mimic_servo %s: %s\n", verb.c_str(), e.what());
    return 1;
  }
  return Usage();
}
