// Family: what the driver needs to know of a servo family beyond its packets: the registers it
// uses (address, size, name for messages), how values are encoded, the model numbers and the baud
// rate table. Two families: Feetech STS (SO-100, SO-101) and Dynamixel X-series on Protocol 2.0
// (Koch, OpenMANIPULATOR-X, WidowX). Sources: the Feetech STS memory table as used by the
// SCServo SDK and LeRobot's tables.py; the ROBOTIS e-Manual's X-series control tables.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "packet.h"

namespace mimic::servo {

struct Register {
  uint16_t address = 0;
  uint16_t size = 0;  // bytes
  const char* name = "";
};

struct Model {
  const char* name;  // e.g. "sts3215", "xl430-w250"
  uint16_t number;   // what the servo reports in its model number register
};

struct Family {
  const char* name;  // "feetech", "dynamixel"
  const PacketCodec* codec;
  Register model_number, id, baud, operating_mode, torque_enable, goal_position, present_position,
      present_velocity, hardware_error;  // hardware_error.size == 0: none (Feetech)
  Register lock;                         // EEPROM lock (Feetech); size 0: none
  // One sync read of `state` returns both present position and velocity, at these offsets.
  Register state;
  uint16_t position_offset, velocity_offset;
  uint8_t position_mode;            // operating mode value for position control
  bool sign_magnitude;              // Feetech: bit 15 is the sign; Dynamixel: two's complement
  double ticks_per_s_per_velocity;  // one unit of present velocity, in ticks per second
  int ticks_per_turn;               // 4096 for STS and X-series
  std::vector<Model> models;
  std::vector<std::pair<int, int>> bauds;  // (baud register value, bits per second)
  // Which instructions a servo answers, by its status return level (the e-Manual's Status Return
  // Level, RAM; Feetech's Response_Status_Level, EEPROM): Ping always; reads from level
  // `reads_reply_from`; writes from `writes_reply_from` (below it a write has no reply).
  Register status_return_level;
  uint8_t reads_reply_from, writes_reply_from;
  // Dynamixel X: with torque off Present Position counts on past one turn (4 bytes, any value);
  // torque on in position mode resets it to the position within one turn (the e-Manual's note
  // on Operating Mode). Feetech STS stays within 0..4095.
  bool multi_turn_when_off;
  int max_id;  // the highest id a servo may have (Dynamixel 252; Feetech 253: 254 is broadcast)

  // `ticks` modulo ticks_per_turn, in [0, ticks_per_turn).
  int32_t WithinTurn(int32_t ticks) const;
  // The position within one turn that the servo holds in position mode: WithinTurn (as read, for
  // a family whose readings never leave the turn).
  int32_t OneTurn(int32_t ticks) const { return multi_turn_when_off ? WithinTurn(ticks) : ticks; }

  // The register's name at `address` for messages ("present_position (56)"), or "register N";
  // `size` tells the combined `state` read from the single register at the same address.
  std::string RegisterName(uint16_t address, uint16_t size = 0) const;
  // Little-endian value of `size` bytes at `p`, decoded as the family encodes it.
  int32_t Decode(const uint8_t* p, int size) const;
  Bytes Encode(int32_t value, int size) const;
  const Model* FindModel(const std::string& name) const;
  const Model* FindModel(uint16_t number) const;
  std::string ModelName(uint16_t number) const;  // "sts3215 (777)" or "unknown model 1234"
  std::string ModelList() const;                 // "sts3215, sts3250, ..."
  int BaudValue(int bps) const;                  // register value; -1 if unsupported
};

const Family& Feetech();
const Family& Dynamixel();
// "feetech" or "dynamixel"; nullptr otherwise.
const Family* FindFamily(const std::string& name);

}  // namespace mimic::servo
