// Fuzz harness: the strict TOML configuration loader (schema, ranges, cross-field checks), and
// formatting what loaded.
#include <string_view>

#include "rt/pipeline/config_loader.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto c = sylva::load_config_text(text, "fuzz.toml");
  if (c) (void)sylva::format_config(*c);
  return 0;
}
