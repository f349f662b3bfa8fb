// The fuzz corpus replayed as an ordinary test (any compiler): feeds every file under the given
// files or directories to LLVMFuzzerTestOneInput once. Exit 1 when a path is missing or no input
// was found; a crash fails the test by itself (and under ASan/UBSan, a memory error).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "tests/fuzz/fuzz_common.hpp"

int main(int argc, char** argv) {
  std::size_t inputs = 0;
  auto run = [&](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    ++inputs;
  };
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path p(argv[i]);
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec)) {
      std::vector<std::filesystem::path> files;
      for (const auto& e : std::filesystem::recursive_directory_iterator(p)) {
        if (e.is_regular_file()) files.push_back(e.path());
      }
      std::sort(files.begin(), files.end());
      for (const auto& f : files) run(f);
    } else if (std::filesystem::is_regular_file(p, ec)) {
      run(p);
    } else {
      std::fprintf(stderr, "fuzz replay: %s: not found\n", argv[i]);
      return 1;
    }
  }
  std::printf("fuzz replay: %zu inputs, no crash\n", inputs);
  return inputs > 0 ? 0 : 1;
}
