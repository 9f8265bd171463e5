// The servo bus layer: bytes on the wire for each instruction of both protocols (the vectors of
// issue 18, checked against the ROBOTIS Protocol 2.0 e-Manual's examples and the Feetech STS
// packet rules), Dynamixel byte stuffing, status packets and their error bits, and the bus
// transactions against the fake servo chains with each fault the bus must name.
#include "servo_bus.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>

#include "fake_servo_bus.h"
#include "packet.h"

namespace mimic::servo {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

Bytes FromHex(const std::string& text) {
  Bytes out;
  std::istringstream in(text);
  std::string byte;
  while (in >> byte) out.push_back(static_cast<uint8_t>(std::stoi(byte, nullptr, 16)));
  return out;
}

Frame ScanOne(const PacketCodec& codec, const Bytes& bytes, ScanResult want = ScanResult::kFrame) {
  Frame f;
  size_t consumed = 0;
  std::string why;
  EXPECT_EQ(codec.Scan(bytes.data(), bytes.size(), &f, &consumed, &why), want) << why;
  return f;
}

// ---- Feetech STS: FF FF ID LEN INST params CHK, CHK = ~(ID + LEN + INST + params) ----

TEST(FeetechPacket, IssueVectors) {
  const PacketCodec& c = *Feetech().codec;
  EXPECT_EQ(Hex(c.Ping(1)), "FF FF 01 02 01 FB");
  EXPECT_EQ(Hex(c.Write(1, 42, Feetech().Encode(2048, 2))), "FF FF 01 05 03 2A 00 08 C4");
  EXPECT_EQ(Hex(c.Read(1, 56, 2)), "FF FF 01 04 02 38 02 BE");
}

TEST(FeetechPacket, SyncReadAndSyncWrite) {
  const PacketCodec& c = *Feetech().codec;
  // Broadcast id, LEN = 2 (addr, len) + ids + 2; checksums worked out by hand.
  EXPECT_EQ(Hex(c.SyncRead({1, 2, 3}, 56, 4)), "FF FF FE 07 82 38 04 01 02 03 36");
  EXPECT_EQ(Hex(c.SyncWrite({1, 2}, 42, 2, {{0x00, 0x08}, {0xFF, 0x07}})),
            "FF FF FE 0A 83 2A 02 01 00 08 02 FF 07 37");
}

TEST(FeetechPacket, SignMagnitudeValues) {
  const Family& f = Feetech();
  EXPECT_EQ(Hex(f.Encode(-5, 2)), "05 80");  // bit 15 is the sign
  EXPECT_EQ(Hex(f.Encode(2048, 2)), "00 08");
  const Bytes b = FromHex("05 80");
  EXPECT_EQ(f.Decode(b.data(), 2), -5);
}

TEST(FeetechPacket, StatusPacketsAndTheirErrorBits) {
  const PacketCodec& c = *Feetech().codec;
  // Servo 1 answers a read of present position: 2048, no error.
  Frame f = ScanOne(c, FromHex("FF FF 01 04 00 00 08 F2"));
  uint8_t error = 0xFF;
  Bytes data;
  ASSERT_TRUE(c.SplitStatus(f, &error, &data));
  EXPECT_EQ(f.id, 1);
  EXPECT_EQ(error, 0);
  EXPECT_EQ(Hex(data), "00 08");
  EXPECT_EQ(Hex(c.EncodeStatus(1, 0, {0x00, 0x08})), "FF FF 01 04 00 00 08 F2");
  EXPECT_EQ(c.DescribeError(0x01), "input voltage out of range");
  EXPECT_EQ(c.DescribeError(0x24), "overheating, overload");
  EXPECT_EQ(c.DescribeError(0x08), "overcurrent");
  ScanOne(c, FromHex("FF FF 01 04 00 00 08 F3"), ScanResult::kCorrupt);
  // Garbage before a header is skipped.
  f = ScanOne(c, FromHex("00 13 FF FF 01 02 00 FC"));
  EXPECT_EQ(f.id, 1);
}

// ---- Dynamixel 2.0: FF FF FD 00 ID LEN_L LEN_H INST params CRC_L CRC_H ----

TEST(DynamixelPacket, IssueVectors) {
  const PacketCodec& c = *Dynamixel().codec;
  EXPECT_EQ(Hex(c.Ping(1)), "FF FF FD 00 01 03 00 01 19 4E");
  EXPECT_EQ(Hex(c.Read(1, 132, 4)), "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15");
  EXPECT_EQ(Hex(c.Write(1, 116, Dynamixel().Encode(512, 4))),
            "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89");
}

TEST(DynamixelPacket, EManualSyncExamples) {
  const PacketCodec& c = *Dynamixel().codec;
  // e-Manual, Protocol 2.0: Sync Read of present position (132, 4 bytes) of ids 1 and 2; Sync
  // Write of goal position (116, 4 bytes): id 1 -> 150, id 2 -> 170.
  EXPECT_EQ(Hex(c.SyncRead({1, 2}, 132, 4)), "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA");
  EXPECT_EQ(
      Hex(c.SyncWrite({1, 2}, 116, 4, {Dynamixel().Encode(150, 4), Dynamixel().Encode(170, 4)})),
      "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87");
}

TEST(DynamixelPacket, EManualStatusPackets) {
  const PacketCodec& c = *Dynamixel().codec;
  uint8_t error = 0xFF;
  Bytes data;
  // Ping reply: model number 1030 (0x0406), firmware 38.
  Frame f = ScanOne(c, FromHex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"));
  ASSERT_TRUE(c.SplitStatus(f, &error, &data));
  EXPECT_EQ(error, 0);
  EXPECT_EQ(Hex(data), "06 04 26");
  // Sync read replies: id 1 at 166, id 2 at 2079.
  f = ScanOne(c, FromHex("FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE"));
  ASSERT_TRUE(c.SplitStatus(f, &error, &data));
  EXPECT_EQ(f.id, 2);
  EXPECT_EQ(Dynamixel().Decode(data.data(), 4), 2079);
  EXPECT_EQ(Hex(c.EncodeStatus(1, 0, Dynamixel().Encode(166, 4))),
            "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0");
  EXPECT_EQ(Hex(c.EncodeStatus(1, 0, {})), "FF FF FD 00 01 04 00 55 00 A1 0C");
  ScanOne(c, FromHex("FF FF FD 00 01 04 00 55 00 A1 0D"), ScanResult::kCorrupt);
}

TEST(DynamixelPacket, ByteStuffing) {
  const DynamixelCodec c;
  // FF FF FD among the parameters gets an extra FD; LEN counts it and the CRC covers it.
  const Bytes params = {0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x00};
  const Bytes packet = c.Encode(1, kWrite, params);
  EXPECT_EQ(Hex(Bytes(packet.begin(), packet.end() - 2)),
            "FF FF FD 00 01 0A 00 03 74 00 FF FF FD FD 00");
  const uint16_t crc = DynamixelCodec::Crc(packet.data(), packet.size() - 2);
  EXPECT_EQ(packet[packet.size() - 2], crc & 0xFF);
  const Frame f = ScanOne(c, packet);
  EXPECT_EQ(f.instruction, kWrite);
  EXPECT_EQ(f.params, params);  // unstuffed
  EXPECT_EQ(DynamixelCodec::Unstuff(DynamixelCodec::Stuff(FromHex("FF FF FD FD FF FF FD")).data(),
                                    DynamixelCodec::Stuff(FromHex("FF FF FD FD FF FF FD")).size()),
            FromHex("FF FF FD FD FF FF FD"));
}

TEST(DynamixelPacket, ErrorByteAndHardwareErrorBits) {
  const DynamixelCodec c;
  EXPECT_THAT(c.DescribeError(0x03), HasSubstr("CRC error"));
  EXPECT_THAT(c.DescribeError(0x07), HasSubstr("access error"));
  EXPECT_EQ(c.DescribeError(0x80), "hardware alert");
  EXPECT_EQ(DynamixelCodec::DescribeHardwareError(0x25),
            "input voltage out of range, overheating, overload");
  EXPECT_EQ(DynamixelCodec::DescribeHardwareError(0x10), "electrical shock (short circuit)");
}

// ---- The bus against the fake chains ----

class BusTest : public ::testing::TestWithParam<const char*> {
 protected:
  BusTest()
      : family_(*FindFamily(GetParam())),
        fake_(family_, {{1, family_.models[0].number, 1000},
                        {2, family_.models[0].number, 2000},
                        {3, family_.models[0].number, 3000}}) {
    fake_.Start();
    bus_ =
        std::make_unique<ServoBus>(family_, fake_.port(), 1000000, std::chrono::milliseconds(1000));
    bus_->Open();
  }
  const Family& family_;
  FakeServoBus fake_;
  std::unique_ptr<ServoBus> bus_;
};

TEST_P(BusTest, TransactionsPutTheExpectedBytesOnTheWire) {
  uint16_t model = 0;
  ASSERT_TRUE(bus_->Ping(2, &model).ok());
  EXPECT_EQ(model, family_.models[0].number);
  ASSERT_FALSE(fake_.received().empty());
  EXPECT_EQ(fake_.received()[0], family_.codec->Ping(2));
  fake_.ClearReceived();
  ASSERT_TRUE(
      bus_->Write(1, family_.goal_position, family_.Encode(1234, family_.goal_position.size)).ok());
  EXPECT_EQ(fake_.received().at(0),
            family_.codec->Write(1, family_.goal_position.address,
                                 family_.Encode(1234, family_.goal_position.size)));
  EXPECT_EQ(fake_.Register(1, family_.goal_position.address, family_.goal_position.size), 1234);
  Bytes data;
  ASSERT_TRUE(bus_->Read(3, family_.present_position, &data).ok());
  EXPECT_EQ(family_.Decode(data.data(), family_.present_position.size), 3000);
  std::vector<Bytes> all;
  fake_.ClearReceived();
  ASSERT_TRUE(bus_->SyncRead({1, 2, 3}, family_.state, &all).ok());
  EXPECT_EQ(fake_.received().at(0),
            family_.codec->SyncRead({1, 2, 3}, family_.state.address, family_.state.size));
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(family_.Decode(all[1].data() + family_.position_offset, family_.present_position.size),
            2000);
  const std::vector<Bytes> goals = {family_.Encode(1100, family_.goal_position.size),
                                    family_.Encode(2100, family_.goal_position.size),
                                    family_.Encode(3100, family_.goal_position.size)};
  ASSERT_TRUE(bus_->SyncWrite({1, 2, 3}, family_.goal_position, goals).ok());
  ASSERT_TRUE(bus_->Read(3, family_.goal_position, &data).ok());  // after the sync write landed
  EXPECT_EQ(family_.Decode(data.data(), family_.goal_position.size), 3100);
}

// A Feetech ping answered with error bit 0 (input voltage) has the request's very bytes
// (FF FF 01 02 01 FB both ways): it is the reply, unless the adapter echoes and another follows.
TEST_P(BusTest, AReplyThatHasTheRequestsBytesIsTheReplyUnlessAnEchoCameFirst) {
  for (const bool echo : {false, true}) {
    FakeServoBus::Faults f;
    f.alarm_id = 1;
    f.alarm_bits = 0x01;  // Feetech: input voltage, in the error byte; Dynamixel: in register 70
    f.echo = echo;
    fake_.set_faults(f);
    bus_->Open();  // what the bus learnt of the adapter, forgotten
    uint16_t model = 0;
    const BusResult r = bus_->Ping(1, &model);
    EXPECT_EQ(r.code, BusResult::Code::kAlarm) << (echo ? "echo: " : "") << r.message;
    if (family_.hardware_error.size == 0) {
      EXPECT_THAT(r.message, HasSubstr("input voltage")) << r.message;
    }
    f.alarm_id = -1;
    fake_.set_faults(f);
    Bytes data;
    EXPECT_TRUE(bus_->Read(2, family_.present_position, &data).ok()) << (echo ? "echo" : "");
  }
}

// A Dynamixel at status return level 0 (pings only) whose first exchange is a write: found by
// that write, set to answer, and read from afterwards.
TEST_P(BusTest, AServoAnsweringPingsOnlyFoundByAWriteIsReadFromAfterwards) {
  if (family_.reads_reply_from == 0) GTEST_SKIP() << "a Feetech servo always answers reads";
  fake_.SetRegister(2, family_.status_return_level.address, 1, 0);
  EXPECT_TRUE(bus_->Write(2, family_.torque_enable, {1}).ok());
  EXPECT_EQ(fake_.Register(2, family_.torque_enable.address, 1), 1);  // carried out all the same
  Bytes data;
  EXPECT_TRUE(bus_->Read(2, family_.present_position, &data).ok());
  EXPECT_EQ(fake_.Register(2, family_.status_return_level.address, 1), 2);
}

TEST_P(BusTest, EachFaultNamesThePortTheServoAndTheRegister) {
  const std::string port = fake_.port() + ": servo 2, present_position (" +
                           std::to_string(family_.present_position.address) + "): ";
  Bytes data;
  FakeServoBus::Faults f;
  f.corrupt_replies = 1;
  fake_.set_faults(f);
  BusResult r = bus_->Read(2, family_.present_position, &data);
  EXPECT_EQ(r.code, BusResult::Code::kCorrupt);
  EXPECT_THAT(r.message, AllOf(HasSubstr(port), HasSubstr("corrupted reply")));

  f = {};
  f.drop_replies = 1;
  if (family_.reads_reply_from > 0) {
    // Dynamixel: the first read of a servo that times out is probed (a ping, the read again: a
    // servo at a status return level of pings only); a reply lost once is read again.
    fake_.set_faults(f);
    EXPECT_TRUE(bus_->Read(2, family_.present_position, &data).ok());
  }
  fake_.set_faults(f);
  r = bus_->Read(2, family_.present_position, &data);
  EXPECT_EQ(r.code, BusResult::Code::kTimeout);
  EXPECT_THAT(r.message, AllOf(HasSubstr(port), HasSubstr("no reply within 1000 ms")));

  f = {};
  f.wrong_id_replies = 1;
  fake_.set_faults(f);
  r = bus_->Read(2, family_.present_position, &data);
  EXPECT_EQ(r.code, BusResult::Code::kWrongId);
  EXPECT_THAT(r.message, AllOf(HasSubstr(port), HasSubstr("the reply came from servo 3")));

  f = {};
  f.alarm_id = 2;
  f.alarm_bits = 0x20;  // overload
  fake_.set_faults(f);
  r = bus_->Read(2, family_.present_position, &data);
  EXPECT_EQ(r.code, BusResult::Code::kAlarm);
  EXPECT_THAT(r.message, HasSubstr(port));
  EXPECT_THAT(r.message,
              HasSubstr(family_.hardware_error.size > 0 ? "hardware alert" : "overload"));

  f = {};
  fake_.set_faults(f);
  EXPECT_TRUE(bus_->Read(2, family_.present_position, &data).ok());  // the bus recovers
  f.silent_id = 3;
  fake_.set_faults(f);
  std::vector<Bytes> all;
  r = bus_->SyncRead({1, 2, 3}, family_.state, &all);
  EXPECT_EQ(r.code, BusResult::Code::kTimeout);
  EXPECT_EQ(r.id, 3);
  EXPECT_THAT(r.message, HasSubstr(fake_.port() + ": servo 3, "));

  fake_.Unplug();
  r = bus_->Read(1, family_.present_position, &data);
  EXPECT_EQ(r.code, BusResult::Code::kClosed);
  EXPECT_THAT(r.message, HasSubstr("the port is gone"));
}

INSTANTIATE_TEST_SUITE_P(Families, BusTest, ::testing::Values("feetech", "dynamixel"),
                         [](const auto& info) { return std::string(info.param); });

TEST(SerialPort, MissingAndWrongDevicesAreClearErrors) {
  ServoBus missing(Feetech(), "/dev/no_such_adapter", 1000000, std::chrono::milliseconds(5));
  try {
    missing.Open();
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("/dev/no_such_adapter: cannot open"),
                                HasSubstr("/dev/serial/by-id")));
  }
  ServoBus null(Feetech(), "/dev/null", 1000000, std::chrono::milliseconds(5));
  try {
    null.Open();
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), HasSubstr("/dev/null: not a serial port"));
  }
}

}  // namespace
}  // namespace mimic::servo
