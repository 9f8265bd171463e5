#include "calibration.h"

#include <mimic/error.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>

#include "servo_bus.h"

namespace mimic::servo {

double TicksToRad(const JointCalibration& j, double ticks, int ticks_per_turn) {
  return j.direction * (ticks - j.zero) * 2.0 * M_PI / ticks_per_turn;
}

double RadToTicks(const JointCalibration& j, double rad, int ticks_per_turn) {
  return j.zero + j.direction * rad * ticks_per_turn / (2.0 * M_PI);
}

Calibration LoadCalibration(const std::filesystem::path& file) {
  const std::string where = file.string();
  YAML::Node root;
  try {
    root = YAML::LoadFile(where);
  } catch (const std::exception& e) {
    throw Error(where + ": cannot read the calibration file: " + e.what() +
                " (write one with: mimic_servo calibrate)");
  }
  Calibration c;
  if (!root["family"] || !root["joints"] || !root["joints"].IsSequence()) {
    throw Error(where + ": a calibration file needs 'family' and a list 'joints'");
  }
  c.family = root["family"].as<std::string>();
  int index = 0;
  for (const YAML::Node& n : root["joints"]) {
    JointCalibration j;
    const std::string at = where + ": joints[" + std::to_string(index++) + "]";
    try {
      j.name = n["name"].as<std::string>();
      j.id = n["id"].as<int>();
      j.model = n["model"].as<std::string>();
      j.model_number = n["model_number"].as<int>();
      j.zero = n["zero"].as<int32_t>();
      j.direction = n["direction"].as<int>();
      j.min = n["min"].as<int32_t>();
      j.max = n["max"].as<int32_t>();
      j.gripper = n["gripper"] ? n["gripper"].as<bool>() : false;
    } catch (const std::exception& e) {
      throw Error(at + ": needs name, id, model, model_number, zero, direction, min, max (" +
                  e.what() + ")");
    }
    if (j.direction != 1 && j.direction != -1) {
      throw Error(at + " (" + j.name + "): direction is " + std::to_string(j.direction) +
                  "; it must be 1 or -1");
    }
    if (!(j.min < j.max)) {
      throw Error(at + " (" + j.name + "): min " + std::to_string(j.min) + " is not below max " +
                  std::to_string(j.max));
    }
    c.joints.push_back(j);
  }
  return c;
}

void SaveCalibration(const std::filesystem::path& file, const Calibration& c) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "family" << YAML::Value << c.family;
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginSeq;
  for (const JointCalibration& j : c.joints) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << j.name << YAML::Key
        << "id" << YAML::Value << j.id << YAML::Key << "model" << YAML::Value << j.model
        << YAML::Key << "model_number" << YAML::Value << j.model_number << YAML::Key << "zero"
        << YAML::Value << j.zero << YAML::Key << "direction" << YAML::Value << j.direction
        << YAML::Key << "min" << YAML::Value << j.min << YAML::Key << "max" << YAML::Value << j.max
        << YAML::Key << "gripper" << YAML::Value << j.gripper << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  std::ofstream f(file);
  f << "# mimic servo calibration, written by mimic_servo calibrate. position (rad) =\n"
       "# direction * (ticks - zero) * 2 pi / 4096; min and max are the joint's limits in ticks.\n"
    << out.c_str() << "\n";
  if (!f) throw Error(file.string() + ": cannot write the calibration file");
}

void CheckCalibration(const Calibration& c, const std::filesystem::path& file, const Family& family,
                      const ArmLayout& layout, const std::vector<uint16_t>& found_models) {
  const std::string where = file.string() + ": ";
  const std::string again = "; calibrate this arm again (mimic_servo calibrate)";
  if (c.family != family.name) {
    throw Error(where + "written for " + c.family + " servos, this arm has " + family.name +
                " servos" + again);
  }
  if (c.joints.size() != layout.joints.size()) {
    throw Error(where + "calibrates " + std::to_string(c.joints.size()) + " joints, the arm has " +
                std::to_string(layout.joints.size()) + again);
  }
  for (size_t i = 0; i < c.joints.size(); ++i) {
    const JointCalibration& j = c.joints[i];
    if (j.name != layout.joints[i] || j.id != layout.ids[i]) {
      throw Error(where + "joint " + std::to_string(i) + " is '" + j.name + "' on servo " +
                  std::to_string(j.id) + ", the arm has '" + layout.joints[i] + "' on servo " +
                  std::to_string(layout.ids[i]) + again);
    }
    if (j.model_number != found_models[i]) {
      throw Error(where + "joint '" + j.name + "' was calibrated on servo " + std::to_string(j.id) +
                  " as " + family.ModelName(static_cast<uint16_t>(j.model_number)) +
                  ", but servo " + std::to_string(j.id) + " reports " +
                  family.ModelName(found_models[i]) + " (another arm's file?)" + again);
    }
  }
}

namespace {

std::vector<int32_t> ReadPositions(ServoBus& bus, const ArmLayout& layout) {
  const Family& f = bus.family();
  std::vector<Bytes> data;
  const BusResult r = bus.SyncRead(layout.ids, f.present_position, &data);
  if (!r.ok()) throw Error(r.message);
  std::vector<int32_t> out;
  // A Dynamixel with torque off counts on past one turn: the position within the turn is what
  // it holds once torque is on, so a range across the turn's 0/4095 shows as a jump (below).
  for (const Bytes& d : data) out.push_back(f.OneTurn(f.Decode(d.data(), f.present_position.size)));
  return out;
}

}  // namespace

Calibration RunCalibration(ServoBus& bus, const ArmLayout& layout, CalibrationUi& ui) {
  const Family& f = bus.family();
  const size_t n = layout.ids.size();
  Calibration c;
  c.family = f.name;
  std::vector<uint16_t> models(n);
  for (size_t i = 0; i < n; ++i) {
    BusResult r = bus.Ping(layout.ids[i], &models[i]);
    if (!r.ok()) throw Error(r.message);
    const Model* want = f.FindModel(layout.models[i]);
    if (want == nullptr || want->number != models[i]) {
      throw Error(bus.port() + ": servo " + std::to_string(layout.ids[i]) + ", " +
                  f.RegisterName(f.model_number.address) + ": is " + f.ModelName(models[i]) +
                  ", joint '" + layout.joints[i] + "' expects " + layout.models[i]);
    }
    r = bus.Write(layout.ids[i], f.torque_enable, {0});
    if (!r.ok()) throw Error(r.message);
  }
  ui.Say(
      "Torque is off. Move the arm by hand to the middle of every joint's range (for the "
      "gripper: anywhere), then press Enter.");
  if (!ui.WaitForUser([] {})) throw Error("calibration given up: no answer");
  const std::vector<int32_t> middle = ReadPositions(bus, layout);
  std::vector<int32_t> lo = middle, hi = middle, last = middle;
  std::string wrapped;
  ui.Say(
      "Now move every joint slowly to both of its limits, one after the other. Press Enter "
      "when all have been to both ends.");
  const bool done = ui.WaitForUser([&] {
    const std::vector<int32_t> p = ReadPositions(bus, layout);
    for (size_t i = 0; i < n; ++i) {
      if (std::abs(p[i] - last[i]) > f.ticks_per_turn / 2 && wrapped.empty()) {
        wrapped = layout.joints[i];
      }
      lo[i] = std::min(lo[i], p[i]);
      hi[i] = std::max(hi[i], p[i]);
      last[i] = p[i];
    }
  });
  if (!done) throw Error("calibration given up: no answer");
  int32_t closed = 0;
  size_t gripper = n;
  for (size_t i = 0; i < n; ++i) {
    if (layout.joints[i] == layout.gripper) gripper = i;
  }
  if (gripper < n) {
    ui.Say("Close the gripper fully and press Enter.");
    if (!ui.WaitForUser([] {})) throw Error("calibration given up: no answer");
    closed = ReadPositions(bus, layout)[gripper];
  }
  if (!wrapped.empty()) {
    throw Error(bus.port() + ": joint '" + wrapped +
                "' crossed the encoder's wrap point (0/4095 ticks): turn its horn by half a turn "
                "so that its range lies inside one turn, then calibrate again");
  }
  for (size_t i = 0; i < n; ++i) {
    JointCalibration j;
    j.name = layout.joints[i];
    j.id = layout.ids[i];
    j.model = layout.models[i];
    j.model_number = models[i];
    j.min = lo[i];
    j.max = hi[i];
    if (hi[i] - lo[i] < f.ticks_per_turn / 36) {  // 10 degrees
      throw Error(bus.port() + ": servo " + std::to_string(j.id) + ", " +
                  f.RegisterName(f.present_position.address) + ": joint '" + j.name +
                  "' moved only " + std::to_string(hi[i] - lo[i]) +
                  " ticks; move it to both of its limits");
    }
    if (i == gripper) {
      j.gripper = true;
      j.zero = closed;
      j.direction = (closed - lo[i] <= hi[i] - closed) ? 1 : -1;  // open is positive
    } else {
      j.zero = middle[i];
    }
    c.joints.push_back(j);
  }
  ui.Say("Calibration done.");
  return c;
}

}  // namespace mimic::servo
