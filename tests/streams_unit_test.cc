// The stream bus and the live view's queues, in process: an idle bus formats nothing and
// publishes nowhere; a sink attached late is told every channel first; a viewer that never reads
// costs the publisher nothing but dropped frames, counted; the Parquet writer refuses ragged
// columns. (What other people's readers make of the files: tests/streams_test.sh,
// tests/lerobot_test.sh.)
#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <mimic/error.h>

#include "export/parquet_writer.h"
#include "host/json_text.h"
#include "host/streams.h"
#include "streams/foxglove_server.h"

namespace mimic {
namespace {

namespace beast = boost::beast;
namespace net = boost::asio;

class CountingSink : public StreamSink {
 public:
  void Advertise(const StreamChannel& c) override { advertised.push_back(c.topic); }
  void Write(const StreamChannel&, uint64_t, std::string_view data) override { written.emplace_back(data); }
  void Close() override { closed = true; }
  std::vector<std::string> advertised, written;
  bool closed = false;
};

TEST(StreamBus, IdleWithoutSinksAndAdvertisesEveryChannelToALateSink) {
  StreamBus bus;
  EXPECT_FALSE(bus.active());
  const StreamChannel& a = bus.Channel("/a", "mimic.A", "{}");
  const StreamChannel& again = bus.Channel("/a", "other", "{\"x\":1}");
  EXPECT_EQ(&a, &again);  // one channel per topic
  bus.Publish(a, 1, "lost");  // nobody listens: nothing happens
  auto sink = std::make_shared<CountingSink>();
  bus.Attach(sink);
  EXPECT_TRUE(bus.active());
  bus.Channel("/b", "mimic.B", "{}");
  EXPECT_EQ(sink->advertised, (std::vector<std::string>{"/a", "/b"}));
  bus.Publish(a, 2, "kept");
  EXPECT_EQ(sink->written, (std::vector<std::string>{"kept"}));
  bus.CloseAll();
  EXPECT_TRUE(sink->closed);
  EXPECT_FALSE(bus.active());
}

TEST(JsonText, WritesValidJsonWithEscapesAndNullForNonFinite) {
  JsonText j;
  j.Open().Key("a\"b").Str("line\nbreak").Key("x").Nums(std::vector<double>{1.5, NAN, -2}).Key("t").Time(1500000001);
  j.Close();
  const auto parsed = nlohmann::json::parse(j.str());
  EXPECT_EQ(parsed["a\"b"], "line\nbreak");
  EXPECT_EQ(parsed["x"][0], 1.5);
  EXPECT_TRUE(parsed["x"][1].is_null());
  EXPECT_EQ(parsed["t"]["sec"], 1);
  EXPECT_EQ(parsed["t"]["nsec"], 500000001);
}

TEST(FoxgloveServer, AViewerThatNeverReadsGetsFramesDroppedAndCountedNotTheRunBlocked) {
  FoxgloveServer::Options o;
  o.port = 0;
  o.max_messages = 8;
  o.max_bytes = 1 << 20;
  auto server = std::make_shared<FoxgloveServer>(o);
  StreamBus bus;
  bus.Attach(server);
  const StreamChannel& c = bus.Channel("/big", "mimic.Big", "{}");
  // A viewer that subscribes and then stops reading.
  net::io_context ioc;
  beast::websocket::stream<net::ip::tcp::socket> ws(ioc);
  ws.next_layer().connect({net::ip::make_address("127.0.0.1"), uint16_t(server->port())});
  ws.set_option(beast::websocket::stream_base::decorator(
      [](beast::websocket::request_type& r) { r.set(beast::http::field::sec_websocket_protocol, "foxglove.websocket.v1"); }));
  beast::websocket::response_type response;
  ws.handshake(response, "127.0.0.1", "/");
  EXPECT_EQ(response[beast::http::field::sec_websocket_protocol], "foxglove.websocket.v1");
  beast::flat_buffer buffer;
  for (int k = 0; k < 2; ++k) {  // serverInfo, then the advertise of /big
    ws.read(buffer);
    const auto j = nlohmann::json::parse(beast::buffers_to_string(buffer.data()));
    buffer.consume(buffer.size());
    if (k == 0) {
      EXPECT_EQ(j["op"], "serverInfo");
    } else {
      ASSERT_EQ(j["op"], "advertise");
      EXPECT_EQ(j["channels"][0]["topic"], "/big");
    }
  }
  ws.write(net::buffer(nlohmann::json{{"op", "subscribe"}, {"subscriptions", {{{"id", 7}, {"channelId", c.id}}}}}.dump()));
  for (int i = 0; i < 200 && !server->Wants(c); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(server->Wants(c));
  // 64 MB at a viewer that reads nothing: more than the socket buffers and the queue hold.
  const std::string payload(256 * 1024, 'x');
  for (int i = 0; i < 256; ++i) bus.Publish(c, uint64_t(i), payload);
  EXPECT_GT(server->dropped(), 0u);
  EXPECT_LE(server->sent(), 256u);
  EXPECT_EQ(server->sent() + server->dropped(), 256u);
  // The first frame the viewer gets is a Message Data frame of its subscription.
  ws.read(buffer);
  const std::string frame = beast::buffers_to_string(buffer.data());
  ASSERT_GE(frame.size(), 13u);
  EXPECT_EQ(uint8_t(frame[0]), 0x01);
  EXPECT_EQ(uint8_t(frame[1]), 7);
  EXPECT_EQ(frame.size(), 13 + payload.size());
  bus.CloseAll();
}

TEST(ParquetWriter, RefusesColumnsOfDifferentLengths) {
  ParquetWriter w;
  w.Int64("a", {1, 2, 3});
  EXPECT_THROW(w.Float("b", {1.0f}), Error);
}

}  // namespace
}  // namespace mimic
