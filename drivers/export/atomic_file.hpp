// Atomic file replacement: a temporary file in the same directory, fsync, rename, fsync of the
// directory. A reader (or a crash) sees either the old file or the complete new one, never a
// half-written file; a failed write (disk full) leaves the old file in place and removes the
// temporary.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>

#include "core/base/result.hpp"

namespace sylva::exports {

/// The temporary name write_file_atomically uses for `path` (same directory, same extension, so
/// that format drivers that look at the extension accept it).
std::string temporary_path_for(const std::string& path);

/// Writes `bytes` to `path` atomically (see the file comment).
Status write_file_atomically(const std::string& path, std::span<const std::byte> bytes);
Status write_file_atomically(const std::string& path, std::string_view text);

/// Makes a finished `temporary` durable and moves it over `path`: fsync(temporary), rename,
/// fsync(directory). Removes `temporary` on failure.
Status commit_temporary(const std::string& temporary, const std::string& path);

/// write_file_atomically in pieces, for a file too large to hold in memory: open(), any number
/// of write(), then commit(). A failed write or commit removes the temporary and leaves `path`
/// as it was; so does destroying a writer that was never committed.
class AtomicFileWriter {
 public:
  AtomicFileWriter() = default;
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  ~AtomicFileWriter();

  Status open(const std::string& path);
  Status write(std::span<const std::byte> bytes);
  Status commit();

 private:
  void abandon();
  std::string path_;
  std::string temporary_;
  int fd_ = -1;
};

}  // namespace sylva::exports
