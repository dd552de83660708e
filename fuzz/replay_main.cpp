// Replays committed fuzz inputs through a target's LLVMFuzzerTestOneInput (linked with g++, no libFuzzer):
// fuzz_replay_<target> DIR... feeds every file of each DIR (names starting with '.' excepted). A crash, a sanitizer
// report or an exception other than the target's own handling fails the test; so does a missing or empty corpus.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_support.hpp"

namespace {
std::vector<std::filesystem::path> inputs_of(const std::filesystem::path& directory) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(directory))
    if (entry.is_regular_file() && !entry.path().filename().string().starts_with(".")) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

void replay(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::fprintf(stderr, "replay: %s (%zu bytes)\n", file.c_str(), bytes.size());
  LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
}
}  // namespace

int main(int argc, char** argv) {
  std::size_t count = 0;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path directory(argv[i]);
    if (!std::filesystem::is_directory(directory)) {
      std::fprintf(stderr, "replay: %s: not a directory\n", argv[i]);
      return 1;
    }
    for (const auto& file : inputs_of(directory)) {
      replay(file);
      ++count;
    }
  }
  if (count == 0) {
    std::fprintf(stderr, "replay: no input files (give the corpus and regression directories)\n");
    return 1;
  }
  std::printf("replay: %zu inputs, no crash\n", count);
  return 0;
}
