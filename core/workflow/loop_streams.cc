#include "workflow/loop_streams.h"


#include "host/json_text.h"
#include "workflow/jpeg.h"
#include "workflow/episode_loop.h"

namespace mimic {

namespace {

const char* kTime = R"({"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}})";
const char* kColor =
    R"({"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}})";
const char* kPoint2 = R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"}}})";
const char* kNumbers = R"({"type":"array","items":{"type":"number"}})";

std::string Common() {
  return std::string(R"("timestamp":)") + kTime + R"(,"episode":{"type":"integer"},"step":{"type":"integer"})";
}

std::string Schema(const std::string& title, const std::string& properties) {
  return R"({"title":")" + title + R"(","type":"object","properties":{)" + properties + "}}";
}

std::string NamedNumbers(const std::vector<std::string>& names, const std::string& each) {
  std::string s = R"({"type":"object","properties":{)";
  for (size_t i = 0; i < names.size(); ++i) s += (i ? "," : "") + ("\"" + names[i] + "\":") + each;
  return s + "}}";
}

std::string Base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint32_t(uint8_t(in[i])) << 16) | (uint32_t(uint8_t(in[i + 1])) << 8) | uint8_t(in[i + 2]);
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += k[v & 63];
  }
  if (i < in.size()) {
    uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    if (i + 1 < in.size()) v |= uint32_t(uint8_t(in[i + 1])) << 8;
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += i + 1 < in.size() ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

void Colour(JsonText& j, double r, double g, double b, double a = 1.0) {
  j.Open().Key("r").Num(r).Key("g").Num(g).Key("b").Num(b).Key("a").Num(a).Close();
}

void Circle(JsonText& j, uint64_t now, double x, double y, double diameter, double r, double g, double b) {
  j.Open().Key("timestamp").Time(now);
  j.Key("position").Open().Key("x").Num(x).Key("y").Num(y).Close();
  j.Key("diameter").Num(diameter).Key("thickness").Num(2);
  j.Key("fill_color");
  Colour(j, 0, 0, 0, 0);
  j.Key("outline_color");
  Colour(j, r, g, b);
  j.Close();
}

}  // namespace

LoopStreams::LoopStreams(std::string prefix, const TaskLayout& layout, const RobotInfo& robot, std::string camera)
    : prefix_(std::move(prefix)), layout_(layout), camera_(std::move(camera)) {
  for (const JointInfo& j : robot.joints) joints_.push_back(j.name);
}

void LoopStreams::Declare() {
  StreamBus& bus = StreamBus::Global();
  const std::string common = Common();
  if (!camera_.empty()) {
    image_ = &bus.Channel(prefix_ + "/camera", "foxglove.CompressedImage",
                          Schema("foxglove.CompressedImage", std::string(R"("timestamp":)") + kTime +
                                                                 R"(,"frame_id":{"type":"string"},"data":{"type":"string","contentEncoding":"base64"},"format":{"type":"string"})"));
    const std::string circle = std::string(R"({"type":"object","properties":{"timestamp":)") + kTime +
                               R"(,"position":)" + kPoint2 + R"(,"diameter":{"type":"number"},"thickness":{"type":"number"},"fill_color":)" +
                               kColor + R"(,"outline_color":)" + kColor + "}}";
    const std::string points = std::string(R"({"type":"object","properties":{"timestamp":)") + kTime +
                               R"(,"type":{"type":"integer"},"points":{"type":"array","items":)" + kPoint2 +
                               R"(},"outline_color":)" + kColor + R"(,"thickness":{"type":"number"}}})";
    const std::string text = std::string(R"({"type":"object","properties":{"timestamp":)") + kTime +
                             R"(,"position":)" + kPoint2 + R"(,"text":{"type":"string"},"font_size":{"type":"number"},"text_color":)" +
                             kColor + R"(,"background_color":)" + kColor + "}}";
    annotations_ = &bus.Channel(prefix_ + "/camera/annotations", "foxglove.ImageAnnotations",
                                Schema("foxglove.ImageAnnotations", R"("circles":{"type":"array","items":)" + circle +
                                                                        R"(},"points":{"type":"array","items":)" + points +
                                                                        R"(},"texts":{"type":"array","items":)" + text + "}"));
    estimate_ = &bus.Channel(prefix_ + "/estimate", "mimic.Estimate",
                             Schema("mimic.Estimate", common + R"(,"cell":{"type":"integer"},"u":{"type":"number"},"v":{"type":"number"},"confidence":{"type":"number"},"probs":)" +
                                                          kNumbers));
  }
  joint_states_ = &bus.Channel(prefix_ + "/joint_states", "mimic.JointState",
                               Schema("mimic.JointState", common + R"(,"name":{"type":"array","items":{"type":"string"}},"position":)" +
                                                              kNumbers + R"(,"velocity":)" + kNumbers));
  action_ = &bus.Channel(prefix_ + "/action", "mimic.Action",
                         Schema("mimic.Action", common + R"(,"name":{"type":"array","items":{"type":"string"}},"policy":)" + kNumbers +
                                                    R"(,"action":)" + kNumbers));
  std::vector<std::string> parts;
  for (const ObservationPart& p : layout_.observation) parts.push_back(p.name);
  observation_ = &bus.Channel(prefix_ + "/observation", "mimic.Observation",
                              Schema("mimic.Observation", common + R"(,"parts":)" + NamedNumbers(parts, kNumbers)));
  reward_ = &bus.Channel(prefix_ + "/reward", "mimic.Reward",
                         Schema("mimic.Reward", common + R"(,"total":{"type":"number"},"terms":)" +
                                                    NamedNumbers(layout_.reward_terms, R"({"type":"number"})")));
  episode_channel_ = &bus.Channel(
      prefix_ + "/episode", "mimic.Episode",
      Schema("mimic.Episode", std::string(R"("timestamp":)") + kTime +
                                  R"(,"stage":{"type":"string"},"episode":{"type":"integer"},"steps":{"type":"integer"},"return":{"type":"number"},"success":{"type":"boolean"},"success_step":{"type":"integer"},"terminated":{"type":"boolean"},"terms":)" +
                                  NamedNumbers(layout_.reward_terms, R"({"type":"number"})") + R"(,"metrics":)" +
                                  NamedNumbers(layout_.metrics, R"({"type":["number","null"]})")));
  declared_ = true;
}

void LoopStreams::Step(const StepData& d) {
  StreamBus& bus = StreamBus::Global();
  if (!bus.active()) return;
  if (!declared_) Declare();
  const uint64_t now = StreamBus::NowNs();
  JsonText j(true);  // float precision: a recording of the main job stays small
  auto head = [&] {
    j.clear();
    j.Open().Key("timestamp").Time(now).Key("episode").Int(episode_).Key("step").Int(d.t);
  };
  if (d.frame != nullptr && image_ != nullptr && bus.Wants(*image_)) {
    const std::string jpeg = EncodeJpeg(d.frame->image, 90);
    j.clear();
    j.Open().Key("timestamp").Time(now).Key("frame_id").Str(camera_).Key("data").RawStr(Base64(jpeg));
    j.Key("format").Str("jpeg").Close();
    bus.Publish(*image_, now, j.str());
  }
  if (d.frame != nullptr && annotations_ != nullptr && bus.Wants(*annotations_)) {
    const double w = d.frame->image.cols, h = d.frame->image.rows;
    j.clear();
    j.Open().Key("circles").OpenArray();
    if (d.estimate != nullptr && d.estimate->found()) {  // the estimator's point: orange
      Circle(j, now, d.estimate->point.u * w, d.estimate->point.v * h, 0.12 * std::min(w, h), 1.0, 0.55, 0.0);
    }
    if (d.target) Circle(j, now, d.target->u * w, d.target->v * h, 0.12 * std::min(w, h), 0.0, 0.8, 0.0);  // green
    for (const Label& l : d.frame->labels) {  // the truth: small and white
      if (l.visible) Circle(j, now, l.point.u * w, l.point.v * h, 0.05 * std::min(w, h), 1.0, 1.0, 1.0);
    }
    j.CloseArray().Key("points").OpenArray();
    if (d.estimate != nullptr && d.estimate->found() && d.estimate->grid > 0) {  // its cell: a line loop
      const int g = d.estimate->grid, row = d.estimate->cell / g, col = d.estimate->cell % g;
      const double x0 = col * w / g, x1 = (col + 1) * w / g, y0 = row * h / g, y1 = (row + 1) * h / g;
      j.Open().Key("timestamp").Time(now).Key("type").Int(2).Key("points").OpenArray();
      for (const auto& [x, y] : {std::pair{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}) j.Open().Key("x").Num(x).Key("y").Num(y).Close();
      j.CloseArray().Key("outline_color");
      Colour(j, 1.0, 0.55, 0.0, 0.6);
      j.Key("thickness").Num(1).Close();
    }
    j.CloseArray().Key("texts").OpenArray().CloseArray().Close();
    bus.Publish(*annotations_, now, j.str());
  }
  if (d.estimate != nullptr && estimate_ != nullptr && bus.Wants(*estimate_)) {
    head();
    j.Key("cell").Int(d.estimate->cell).Key("u").Num(d.estimate->point.u).Key("v").Num(d.estimate->point.v);
    j.Key("confidence").Num(d.estimate->confidence).Key("probs").Nums(d.estimate->probs).Close();
    bus.Publish(*estimate_, now, j.str());
  }
  auto names = [&] {
    j.Key("name").OpenArray();
    for (const std::string& n : joints_) j.Str(n);
    j.CloseArray();
  };
  if (d.joints != nullptr && bus.Wants(*joint_states_)) {
    head();
    names();
    j.Key("position").Nums(d.joints->position).Key("velocity").Nums(d.joints->velocity).Close();
    bus.Publish(*joint_states_, now, j.str());
  }
  if (d.action != nullptr && bus.Wants(*action_)) {
    head();
    names();
    j.Key("policy").Nums(d.policy_action ? *d.policy_action : *d.action).Key("action").Nums(*d.action).Close();
    bus.Publish(*action_, now, j.str());
  }
  if (d.observation != nullptr && bus.Wants(*observation_)) {
    head();
    j.Key("parts").Open();
    size_t at = 0;
    for (const ObservationPart& p : layout_.observation) {
      j.Key(p.name).OpenArray();
      for (int k = 0; k < p.size && at < d.observation->size(); ++k) j.Num((*d.observation)[at++]);
      j.CloseArray();
    }
    j.Close().Close();
    bus.Publish(*observation_, now, j.str());
  }
  if (d.outcome != nullptr && bus.Wants(*reward_)) {
    double total = 0;
    for (double r : d.outcome->rewards) total += r;
    head();
    j.Key("total").Num(total).Key("terms").Open();
    for (size_t i = 0; i < layout_.reward_terms.size() && i < d.outcome->rewards.size(); ++i) {
      j.Key(layout_.reward_terms[i]).Num(d.outcome->rewards[i]);
    }
    j.Close().Close();
    bus.Publish(*reward_, now, j.str());
  }
}

void LoopStreams::EndEpisode(const EpisodeResult& r) {
  StreamBus& bus = StreamBus::Global();
  if (!bus.active()) return;
  if (!declared_) Declare();
  const uint64_t now = StreamBus::NowNs();
  JsonText j;
  j.Open().Key("timestamp").Time(now).Key("stage").Str(bus.stage()).Key("episode").Int(episode_);
  j.Key("steps").Int(r.steps).Key("return").Num(r.ret).Key("success").Bool(r.success);
  j.Key("success_step").Int(r.success_step).Key("terminated").Bool(r.terminated).Key("terms").Open();
  for (size_t i = 0; i < layout_.reward_terms.size() && i < r.terms.size(); ++i) j.Key(layout_.reward_terms[i]).Num(r.terms[i]);
  j.Close().Key("metrics").Open();
  for (size_t i = 0; i < layout_.metrics.size() && i < r.metrics.size(); ++i) j.Key(layout_.metrics[i]).Num(r.metrics[i]);
  j.Close().Close();
  bus.Publish(*episode_channel_, now, j.str());
}

}  // namespace mimic
