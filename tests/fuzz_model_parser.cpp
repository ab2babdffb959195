// libFuzzer target for the model parser: each input is the text of a model
// file. It must parse into a usable model (validate() passes, every number
// finite) or be refused with ModelError; any other exception, a trap or a
// sanitizer report is a finding. Built only when the compiler is clang
// (tests/CMakeLists.txt), e.g.
//   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DPPCM_BUILD_BENCHMARKS=OFF
//   cmake --build build-fuzz --target ppcm_model_fuzzer
//   mkdir -p corpus && build-fuzz/bin/ppcm model > corpus/default.json
//   build-fuzz/bin/ppcm_model_fuzzer -max_total_time=600 corpus
// ctest runs it briefly (ppcm_model_fuzzer_short) from the default model.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "ppcm/core/model_json.hpp"

namespace {

bool usable(const ppcm::Model& m) {
  bool ok = std::isfinite(m.prismatic_limits.min + m.prismatic_limits.max + m.revolute_limits.min +
                          m.revolute_limits.max + m.drive.wheel_radius + m.drive.passive_radius);
  for (int i = 0; i < ppcm::kNumLimbs; ++i) {
    const ppcm::StripProperties& s = m.strips[i];
    ok = ok && std::isfinite(s.bending_stiffness()) && s.bending_stiffness() > 0 &&
         std::isfinite(s.axial_stiffness()) && s.axial_stiffness() > 0 && m.rails[i].origin.allFinite() &&
         m.rails[i].direction.allFinite() && m.attachments[i].allFinite() && std::isfinite(m.clamp_angles[i]);
  }
  return ok;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;  // not JSON: load_model_file's syntax error, tested in test_fuzz.cpp
  ppcm::Model m;
  try {
    m = ppcm::model_from_json(j);
  } catch (const ppcm::ModelError&) {
    return 0;  // refused, as documented
  }
  ppcm::validate(m);  // uncaught if the parser let an invalid model through
  if (!usable(m)) __builtin_trap();
  return 0;
}
