// Atomic file replacement (see atomic_file.hpp).
#include "drivers/export/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace sylva::exports {
namespace {

Status errno_error(const std::string& what, const std::string& path) {
  return fail(ErrorCode::kIo, path + ": " + what + " failed: " + std::strerror(errno));
}

Status fsync_path(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) return errno_error("open for fsync", path);
  const int rc = ::fsync(fd);
  const int saved = errno;
  ::close(fd);
  errno = saved;
  if (rc != 0) return errno_error("fsync", path);
  return {};
}

std::string directory_of(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  return parent.empty() ? std::filesystem::current_path().string() : parent.string();
}

}  // namespace

std::string temporary_path_for(const std::string& path) {
  // Built by appending: GCC 12 warns falsely (-Wrestrict) on a chain of operator+ here.
  const std::filesystem::path p(path);
  std::string name(".");
  name.append(p.stem().string());
  name.append(".tmp");
  name.append(std::to_string(::getpid()));
  name.append(p.extension().string());
  return (p.parent_path() / name).string();
}

Status write_file_atomically(const std::string& path, std::span<const std::byte> bytes) {
  AtomicFileWriter writer;
  if (auto s = writer.open(path); !s) return s;
  if (auto s = writer.write(bytes); !s) return s;
  return writer.commit();
}

AtomicFileWriter::~AtomicFileWriter() { abandon(); }

void AtomicFileWriter::abandon() {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  ::unlink(temporary_.c_str());
}

Status AtomicFileWriter::open(const std::string& path) {
  abandon();
  path_ = path;
  temporary_ = temporary_path_for(path);
  fd_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) return errno_error("open", temporary_);
  return {};
}

Status AtomicFileWriter::write(std::span<const std::byte> bytes) {
  if (fd_ < 0) return fail(ErrorCode::kIo, path_ + ": write to a file that is not open");
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = ENOSPC;
      Status s = errno_error("write (disk full?)", temporary_);
      abandon();
      return s;
    }
    done += static_cast<std::size_t>(n);
  }
  return {};
}

Status AtomicFileWriter::commit() {
  if (fd_ < 0) return fail(ErrorCode::kIo, path_ + ": commit of a file that is not open");
  if (::fsync(fd_) != 0) {
    Status s = errno_error("fsync", temporary_);
    abandon();
    return s;
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    Status s = errno_error("close", temporary_);
    ::unlink(temporary_.c_str());
    return s;
  }
  if (::rename(temporary_.c_str(), path_.c_str()) != 0) {
    Status s = errno_error("rename", path_);
    ::unlink(temporary_.c_str());
    return s;
  }
  return fsync_path(directory_of(path_), O_RDONLY | O_DIRECTORY);
}

Status write_file_atomically(const std::string& path, std::string_view text) {
  return write_file_atomically(path, std::as_bytes(std::span(text.data(), text.size())));
}

Status commit_temporary(const std::string& temporary, const std::string& path) {
  if (auto s = fsync_path(temporary, O_RDONLY); !s) {
    ::unlink(temporary.c_str());
    return s;
  }
  if (::rename(temporary.c_str(), path.c_str()) != 0) {
    Status s = errno_error("rename", path);
    ::unlink(temporary.c_str());
    return s;
  }
  return fsync_path(directory_of(path), O_RDONLY | O_DIRECTORY);
}

}  // namespace sylva::exports
