// libFuzzer target: the model file reader, dynamics::loadModel, on arbitrary bytes.
//
// A refusal is a std::exception (loadModel documents std::invalid_argument naming the file, key
// and link). Anything else is a finding: a sanitizer report, a crash, a hang or an out-of-memory
// (bounded by the fuzz test's -timeout and -rss_limit_mb), or an accepted model that does not load
// back exactly from what modelToJson writes of it (saveModel's promise).
#include "armopt/dynamics/model.hpp"

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <exception>

#include "fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace dyn = armopt::dynamics;
  const std::string path = armopt::fuzz::writeInput("model.json", data, size);
  dyn::Model model;
  try {
    model = dyn::loadModel(path);
  } catch (const std::exception&) {
    return 0;
  }
  const nlohmann::json saved = dyn::modelToJson(model);
  try {
    if (dyn::modelToJson(dyn::modelFromJson(saved, "saved")) != saved) std::abort();
  } catch (const std::exception&) {
    std::abort();  // an accepted model whose own file is refused
  }
  return 0;
}
