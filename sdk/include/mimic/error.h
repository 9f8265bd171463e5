// mimic::Error: the one exception type mimic throws at set-up time.
//
// Two error regimes run through mimic (see docs/plugin-guide.md):
//  - set-up (construction, Configure, Reset, Load): throw mimic::Error with a message that names
//    the file, the field and the bad value;
//  - the control loop (Grab, Locate, Act, Apply, ...): return a mimic::Status.
// The host catches both at the plugin boundary and adds the component and plugin names.
#pragma once

#include <stdexcept>
#include <string>

namespace mimic {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what);
  ~Error() override;  // out of line: the typeinfo lives in libmimic_sdk, shared by all plugins
};

}  // namespace mimic
