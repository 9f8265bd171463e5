// Fuzzes the pipeline YAML parser and the validator (against the test plugins' schemas): any
// input must give a pipeline or diagnostics, never a crash, a hang or undefined behaviour.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pipeline.h"
#include "registry.h"
#include "validate.h"

namespace {
mimic::Registry* registry = nullptr;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  registry = new mimic::Registry();
  registry->Scan({{MIMIC_FUZZ_PLUGIN_DIR, "fuzz"}});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<mimic::Diagnostic> diagnostics;
  mimic::PipelineSpec spec = mimic::ParsePipelineText(text, "fuzz.yaml", diagnostics);
  if (!diagnostics.empty()) {
    for (const auto& d : diagnostics) (void)mimic::FormatDiagnostic(d);
    return 0;
  }
  mimic::ValidatedPipeline out;
  for (const auto& d : mimic::Validate(spec, *registry, &out)) (void)mimic::FormatDiagnostic(d);
  return 0;
}
