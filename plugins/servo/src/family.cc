#include "family.h"

namespace mimic::servo {

std::string Family::RegisterName(uint16_t address, uint16_t size) const {
  if (address == state.address && size == state.size) {
    return std::string(state.name) + " (" + std::to_string(address) + ")";
  }
  for (const Register* r :
       {&model_number, &id, &baud, &operating_mode, &torque_enable, &goal_position,
        &present_position, &present_velocity, &hardware_error, &lock, &status_return_level}) {
    if (r->size > 0 && r->address == address) {
      return std::string(r->name) + " (" + std::to_string(address) + ")";
    }
  }
  return "register " + std::to_string(address);
}

int32_t Family::Decode(const uint8_t* p, int size) const {
  uint32_t raw = 0;
  for (int i = size - 1; i >= 0; --i) raw = (raw << 8) | p[i];
  if (sign_magnitude && size == 2) {
    const int32_t magnitude = static_cast<int32_t>(raw & 0x7FFF);
    return (raw & 0x8000) ? -magnitude : magnitude;
  }
  if (size == 4) return static_cast<int32_t>(raw);
  if (size == 2) return static_cast<int16_t>(raw);
  return static_cast<int32_t>(raw);  // one byte: unsigned
}

Bytes Family::Encode(int32_t value, int size) const {
  uint32_t raw = static_cast<uint32_t>(value);
  if (sign_magnitude && size == 2) {
    raw = value < 0 ? (static_cast<uint32_t>(-value) & 0x7FFF) | 0x8000 : (value & 0x7FFF);
  }
  Bytes out(static_cast<size_t>(size));
  for (int i = 0; i < size; ++i) out[i] = static_cast<uint8_t>(raw >> (8 * i));
  return out;
}

const Model* Family::FindModel(const std::string& model_name) const {
  for (const Model& m : models) {
    if (model_name == m.name) return &m;
  }
  return nullptr;
}

const Model* Family::FindModel(uint16_t number) const {
  for (const Model& m : models) {
    if (number == m.number) return &m;
  }
  return nullptr;
}

std::string Family::ModelName(uint16_t number) const {
  const Model* m = FindModel(number);
  if (m == nullptr) return "unknown model " + std::to_string(number);
  return std::string(m->name) + " (" + std::to_string(number) + ")";
}

std::string Family::ModelList() const {
  std::string out;
  for (const Model& m : models) out += (out.empty() ? "" : ", ") + std::string(m.name);
  return out;
}

int Family::BaudValue(int bps) const {
  for (const auto& [value, rate] : bauds) {
    if (rate == bps) return value;
  }
  return -1;
}

int32_t Family::WithinTurn(int32_t ticks) const {
  const int32_t m = ticks % ticks_per_turn;
  return m < 0 ? m + ticks_per_turn : m;
}

const Family& Feetech() {
  static const FeetechCodec codec;
  static const Family f{
      "feetech",
      &codec,
      /*model_number=*/{3, 2, "model_number"},
      /*id=*/{5, 1, "id"},
      /*baud=*/{6, 1, "baud_rate"},
      /*operating_mode=*/{33, 1, "operating_mode"},
      /*torque_enable=*/{40, 1, "torque_enable"},
      /*goal_position=*/{42, 2, "goal_position"},
      /*present_position=*/{56, 2, "present_position"},
      /*present_velocity=*/{58, 2, "present_speed"},
      /*hardware_error=*/{0, 0, ""},
      /*lock=*/{55, 1, "lock"},
      /*state=*/{56, 4, "present_position+present_speed"},
      /*position_offset=*/0,
      /*velocity_offset=*/2,
      /*position_mode=*/0,
      /*sign_magnitude=*/true,
      /*ticks_per_s_per_velocity=*/1.0,  // STS present speed counts steps per second
      /*ticks_per_turn=*/4096,
      {{"sts3215", 777}, {"sts3250", 2825}},
      {{0, 1000000},
       {1, 500000},
       {2, 250000},
       {3, 128000},
       {4, 115200},
       {5, 76800},
       {6, 57600},
       {7, 38400}},
      /*status_return_level=*/{8, 1, "response_status_level"},
      /*reads_reply_from=*/0,
      /*writes_reply_from=*/1,
      /*multi_turn_when_off=*/false,
      /*max_id=*/253,
  };
  return f;
}

const Family& Dynamixel() {
  static const DynamixelCodec codec;
  static const Family f{
      "dynamixel",
      &codec,
      /*model_number=*/{0, 2, "model_number"},
      /*id=*/{7, 1, "id"},
      /*baud=*/{8, 1, "baud_rate"},
      /*operating_mode=*/{11, 1, "operating_mode"},
      /*torque_enable=*/{64, 1, "torque_enable"},
      /*goal_position=*/{116, 4, "goal_position"},
      /*present_position=*/{132, 4, "present_position"},
      /*present_velocity=*/{128, 4, "present_velocity"},
      /*hardware_error=*/{70, 1, "hardware_error_status"},
      /*lock=*/{0, 0, ""},
      /*state=*/{128, 8, "present_velocity+present_position"},
      /*position_offset=*/4,
      /*velocity_offset=*/0,
      /*position_mode=*/3,
      /*sign_magnitude=*/false,
      /*ticks_per_s_per_velocity=*/0.229 * 4096.0 / 60.0,  // 0.229 rev/min per unit
      /*ticks_per_turn=*/4096,
      {{"xl330-m077", 1190},
       {"xl330-m288", 1200},
       {"xl430-w250", 1060},
       {"xc430-w150", 1070},
       {"xm430-w350", 1020},
       {"xm540-w270", 1120}},
      // 7 (4.5 Mbps): X430 and X540 (the XL330 stops at 6).
      {{0, 9600}, {1, 57600}, {2, 115200}, {3, 1000000}, {4, 2000000}, {5, 3000000}, {6, 4000000}, {7, 4500000}},
      /*status_return_level=*/{68, 1, "status_return_level"},
      /*reads_reply_from=*/1,
      /*writes_reply_from=*/2,
      /*multi_turn_when_off=*/true,
      /*max_id=*/252,
  };
  return f;
}

const Family* FindFamily(const std::string& name) {
  if (name == "feetech") return &Feetech();
  if (name == "dynamixel") return &Dynamixel();
  return nullptr;
}

}  // namespace mimic::servo
