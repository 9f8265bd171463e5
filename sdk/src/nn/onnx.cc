#include "mimic/nn/onnx.h"

#include <cstdint>
#include <cstring>
#include <string_view>

#include "mimic/error.h"
#include "mimic/files.h"

namespace mimic::nn {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "ONNX raw_data is little-endian");

// Protocol-buffer encoding (https://protobuf.dev/programming-guides/encoding/): enough of it to
// write ONNX's messages. Repeated scalars are written unpacked, as proto2 (onnx.proto) does.
class Proto {
 public:
  Proto& Varint(int field, uint64_t value) {
    Key(field, 0);
    Raw(value);
    return *this;
  }
  Proto& Int(int field, int64_t value) { return Varint(field, static_cast<uint64_t>(value)); }
  Proto& Bytes(int field, std::string_view bytes) {
    Key(field, 2);
    Raw(bytes.size());
    out_.append(bytes);
    return *this;
  }
  Proto& Message(int field, const Proto& message) { return Bytes(field, message.out_); }
  Proto& Float(int field, float value) {
    Key(field, 5);
    char b[4];
    std::memcpy(b, &value, 4);
    out_.append(b, 4);
    return *this;
  }
  const std::string& bytes() const { return out_; }

 private:
  void Key(int field, int wire) {
    Raw((static_cast<uint64_t>(field) << 3) | static_cast<uint64_t>(wire));
  }
  void Raw(uint64_t v) {
    while (v >= 0x80) {
      out_.push_back(static_cast<char>((v & 0x7f) | 0x80));
      v >>= 7;
    }
    out_.push_back(static_cast<char>(v));
  }
  std::string out_;
};

// onnx.proto field numbers and enums used below.
enum : int {
  kModelIrVersion = 1,
  kModelProducerName = 2,
  kModelProducerVersion = 3,
  kModelDoc = 6,
  kModelGraph = 7,
  kModelOpset = 8,
  kModelMetadata = 14,
  kOpsetDomain = 1,
  kOpsetVersion = 2,
  kGraphNode = 1,
  kGraphName = 2,
  kGraphInitializer = 5,
  kGraphInput = 11,
  kGraphOutput = 12,
  kNodeInput = 1,
  kNodeOutput = 2,
  kNodeName = 3,
  kNodeOpType = 4,
  kNodeAttribute = 5,
  kAttrName = 1,
  kAttrFloat = 2,
  kAttrInt = 3,
  kAttrInts = 8,
  kAttrType = 20,
  kAttrTypeFloat = 1,
  kAttrTypeInt = 2,
  kAttrTypeInts = 7,
  kTensorDims = 1,
  kTensorDataType = 2,
  kTensorName = 8,
  kTensorRawData = 9,
  kTensorFloat = 1,
  kTensorInt64 = 7,
  kValueName = 1,
  kValueType = 2,
  kTypeTensor = 1,
  kTensorTypeElem = 1,
  kTensorTypeShape = 2,
  kShapeDim = 1,
  kDimValue = 1,
  kEntryKey = 1,
  kEntryValue = 2,
};
constexpr int64_t kIrVersion = 7;  // the IR of opset 13
constexpr int64_t kOpset = 13;

Proto IntAttr(const std::string& name, int64_t v) {
  Proto a;
  a.Bytes(kAttrName, name).Int(kAttrInt, v).Int(kAttrType, kAttrTypeInt);
  return a;
}

Proto IntsAttr(const std::string& name, const std::vector<int64_t>& v) {
  Proto a;
  a.Bytes(kAttrName, name);
  for (int64_t x : v) a.Int(kAttrInts, x);
  a.Int(kAttrType, kAttrTypeInts);
  return a;
}

Proto FloatAttr(const std::string& name, float v) {
  Proto a;
  a.Bytes(kAttrName, name).Float(kAttrFloat, v).Int(kAttrType, kAttrTypeFloat);
  return a;
}

// A tensor of type `type` from `bytes` bytes at `data`: raw little-endian data, as x86 holds it,
// already in ONNX's row-major order for `dims`.
Proto RawTensor(const std::string& name, const std::vector<int64_t>& dims, int64_t type,
                const void* data, size_t bytes) {
  Proto t;
  for (int64_t d : dims) t.Int(kTensorDims, d);
  t.Int(kTensorDataType, type).Bytes(kTensorName, name);
  t.Bytes(kTensorRawData, std::string_view(static_cast<const char*>(data), bytes));
  return t;
}

// A float tensor from `count` floats at `data`.
Proto FloatTensor(const std::string& name, const std::vector<int64_t>& dims, const float* data,
                  size_t count) {
  return RawTensor(name, dims, kTensorFloat, data, count * sizeof(float));
}

Proto ValueInfo(const std::string& name, const std::vector<int64_t>& dims) {
  Proto shape;
  for (int64_t d : dims) shape.Message(kShapeDim, Proto().Int(kDimValue, d));
  Proto tensor;
  tensor.Int(kTensorTypeElem, kTensorFloat).Message(kTensorTypeShape, shape);
  Proto type;
  type.Message(kTypeTensor, tensor);
  Proto v;
  v.Bytes(kValueName, name).Message(kValueType, type);
  return v;
}

Proto Node(const std::string& op, const std::string& name, const std::vector<std::string>& inputs,
           const std::string& output, const std::vector<Proto>& attributes = {}) {
  Proto n;
  for (const auto& i : inputs) n.Bytes(kNodeInput, i);
  n.Bytes(kNodeOutput, output).Bytes(kNodeName, name).Bytes(kNodeOpType, op);
  for (const auto& a : attributes) n.Message(kNodeAttribute, a);
  return n;
}

std::vector<int64_t> Dims(const Shape& s) {
  if (s.h == 1 && s.w == 1) return {1, s.c};  // flat features
  return {1, s.c, s.h, s.w};
}

}  // namespace

std::string OnnxModelBytes(const Network& net, const OnnxExportOptions& o) {
  if (net.layer_count() == 0) throw Error("ExportOnnx: the network has no layers");
  Proto graph;
  std::vector<Proto> initializers;
  std::string x = o.input_name;
  for (size_t i = 0; i < net.layer_count(); ++i) {
    const Layer& layer = net.layer(i);
    const bool last = i + 1 == net.layer_count() && !o.softmax && o.output_shape.empty();
    const std::string y = last ? o.output_name : "t" + std::to_string(i);
    const std::string id = "layer" + std::to_string(i);
    if (const auto* conv = dynamic_cast<const Conv2d*>(&layer)) {
      const int k = conv->kernel(), p = conv->padding(), s = conv->stride();
      // mimic's weight is (in_c*k*k) x out_c column-major: out_c blocks of (c, ky, kx), which is
      // ONNX's [out_c, in_c, k, k] row-major.
      initializers.push_back(FloatTensor(id + ".weight",
                                         {conv->out_channels(), conv->in_channels(), k, k},
                                         conv->weight().data(), size_t(conv->weight().size())));
      initializers.push_back(FloatTensor(id + ".bias", {conv->out_channels()}, conv->bias().data(),
                                         size_t(conv->bias().size())));
      graph.Message(kGraphNode, Node("Conv", id, {x, id + ".weight", id + ".bias"}, y,
                                     {IntsAttr("kernel_shape", {k, k}),
                                      IntsAttr("pads", {p, p, p, p}), IntsAttr("strides", {s, s}),
                                      IntsAttr("dilations", {1, 1}), IntAttr("group", 1)}));
    } else if (const auto* pool = dynamic_cast<const MaxPool2d*>(&layer)) {
      const int k = pool->window();
      graph.Message(kGraphNode,
                    Node("MaxPool", id, {x}, y,
                         {IntsAttr("kernel_shape", {k, k}), IntsAttr("strides", {k, k})}));
    } else if (const auto* fc = dynamic_cast<const Linear*>(&layer)) {
      // mimic's weight is in x out column-major, i.e. [out, in] row-major: Gemm with transB.
      initializers.push_back(FloatTensor(id + ".weight", {fc->out_features(), fc->in_features()},
                                         fc->weight().data(), size_t(fc->weight().size())));
      initializers.push_back(FloatTensor(id + ".bias", {fc->out_features()}, fc->bias().data(),
                                         size_t(fc->bias().size())));
      graph.Message(kGraphNode, Node("Gemm", id, {x, id + ".weight", id + ".bias"}, y,
                                     {FloatAttr("alpha", 1.0f), FloatAttr("beta", 1.0f),
                                      IntAttr("transA", 0), IntAttr("transB", 1)}));
    } else if (dynamic_cast<const ReLU*>(&layer)) {
      graph.Message(kGraphNode, Node("Relu", id, {x}, y));
    } else if (dynamic_cast<const Tanh*>(&layer)) {
      graph.Message(kGraphNode, Node("Tanh", id, {x}, y));
    } else if (dynamic_cast<const Flatten*>(&layer)) {
      graph.Message(kGraphNode, Node("Flatten", id, {x}, y, {IntAttr("axis", 1)}));
    } else {
      throw Error("ExportOnnx: layer " + std::to_string(i) + " (" + layer.Describe() +
                  ") has no ONNX export");
    }
    x = y;
  }
  if (o.softmax) {
    const std::string y = o.output_shape.empty() ? o.output_name : "probs";
    graph.Message(kGraphNode, Node("Softmax", "softmax", {x}, y, {IntAttr("axis", 1)}));
    x = y;
  }
  std::vector<int64_t> output_dims = Dims(net.output_shape());
  if (!o.output_shape.empty()) {
    int64_t have = 1, want = 1;
    for (int64_t d : output_dims) have *= d;
    for (int64_t d : o.output_shape) want *= d;
    if (have != want) {
      throw Error("ExportOnnx: output_shape holds " + std::to_string(want) + " values, the network gives " +
                  std::to_string(have));
    }
    initializers.push_back(RawTensor("output_shape", {int64_t(o.output_shape.size())}, kTensorInt64,
                                     o.output_shape.data(), o.output_shape.size() * sizeof(int64_t)));
    graph.Message(kGraphNode, Node("Reshape", "reshape", {x, "output_shape"}, o.output_name));
    output_dims = o.output_shape;
  }
  graph.Bytes(kGraphName, o.graph_name);
  for (const auto& t : initializers) graph.Message(kGraphInitializer, t);
  graph.Message(kGraphInput, ValueInfo(o.input_name, Dims(net.input_shape())));
  graph.Message(kGraphOutput, ValueInfo(o.output_name, output_dims));

  Proto model;
  model.Int(kModelIrVersion, kIrVersion)
      .Bytes(kModelProducerName, "mimic")
      .Bytes(kModelProducerVersion, "0.1.0");
  if (!o.doc.empty()) model.Bytes(kModelDoc, o.doc);
  model.Message(kModelGraph, graph);
  model.Message(kModelOpset, Proto().Bytes(kOpsetDomain, "").Int(kOpsetVersion, kOpset));
  for (const auto& [key, value] : o.metadata)
    model.Message(kModelMetadata, Proto().Bytes(kEntryKey, key).Bytes(kEntryValue, value));
  return model.bytes();
}

void ExportOnnx(const Network& net, const std::filesystem::path& path,
                const OnnxExportOptions& options) {
  WriteFileAtomic(path, OnnxModelBytes(net, options));
}

}  // namespace mimic::nn
