// Fuzzes the weights/checkpoint loader (mimic::nn::LoadBlobFile): a corrupt, truncated or hostile
// file must be refused with mimic::Error, never crash or allocate without bound.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include <mimic/error.h>
#include <mimic/nn/blob_file.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/mimic_fuzz_weights_" + std::to_string(::getpid()) + ".bin";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const mimic::nn::BlobFile f = mimic::nn::LoadBlobFile(path);
    for (const auto& [name, m] : f.blobs) (void)f.Find(name);
  } catch (const mimic::Error&) {
  }
  return 0;
}
