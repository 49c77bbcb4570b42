// What the fuzz targets share: the input bytes as a file, for the readers that take a path.
//
// Each process writes its inputs into one directory of its own under $TMPDIR (or /tmp), created
// on first use and removed at exit, so that targets running side by side (ctest -j2) never read
// each other's file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include <unistd.h>

namespace armopt::fuzz {

class ScratchDirectory {
 public:
  ScratchDirectory() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/armopt_fuzz_XXXXXX";
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("fuzz: cannot create a directory under " + pattern);
    path_ = pattern;
  }
  ~ScratchDirectory() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDirectory(const ScratchDirectory&) = delete;
  ScratchDirectory& operator=(const ScratchDirectory&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline ScratchDirectory& scratch() {
  static ScratchDirectory dir;
  return dir;
}

// Writes the bytes to `relative` (a path inside the scratch directory, its folders created) and
// returns the file's path. The write itself failing is not the reader's fault: it aborts.
inline std::string writeInput(const std::filesystem::path& relative, const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = scratch().path() / relative;
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) std::abort();
  return file.string();
}

}  // namespace armopt::fuzz
