// Output that appears complete or not at all: write to a temporary name in the
// same folder, then rename over the target (atomic on POSIX file systems).
#pragma once
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "errors.hpp"

namespace nlh::app {

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target) : target_(std::move(target)) {
    // renaming over a device, FIFO or socket would replace it with a regular file (as root, a device node)
    std::error_code ec;
    const auto status = std::filesystem::symlink_status(target_, ec);
    if (!ec && std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
      throw InputError(target_.string() + ": exists and is not a regular file (a folder, device, FIFO, socket or "
                                          "link); choose another output path");
    temp_ = target_;
    temp_ += ".tmp." + std::to_string(::getpid());
    out_.open(temp_, std::ios::binary | std::ios::trunc);
    if (!out_) throw InputError(target_.string() + ": cannot open for writing");
    out_.precision(12);
  }
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile() {
    if (!committed_) {
      out_.close();
      std::error_code ec;
      std::filesystem::remove(temp_, ec);
    }
  }
  std::ostream& stream() { return out_; }
  const std::filesystem::path& temp_path() const { return temp_; }
  /// Flush, close and rename into place.
  void commit() {
    out_.flush();
    if (!out_) throw InputError(target_.string() + ": write failed (disk full?)");
    out_.close();
    std::error_code ec;
    std::filesystem::rename(temp_, target_, ec);
    if (ec) throw InputError(target_.string() + ": cannot rename into place: " + ec.message());
    committed_ = true;
  }

 private:
  std::filesystem::path target_, temp_;
  std::ofstream out_;
  bool committed_ = false;
};

/// Writes `text` to `path` atomically.
inline void write_file_atomically(const std::filesystem::path& path, const std::string& text) {
  AtomicFile f(path);
  f.stream() << text;
  f.commit();
}

/// Creates DIR (and parents) or explains why it cannot.
inline void ensure_directory(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw InputError(dir.string() + ": cannot create output folder" + (ec ? ": " + ec.message() : ""));
}

}  // namespace nlh::app
