// Atomic whole-file writes (see retro_tools/atomic_file.hpp).
#include "retro_tools/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <vector>

namespace retro::tools {
namespace {

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string name_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// The process umask (read once: umask() can only be read by setting it, so it is set back at once,
// before any other thread of the tools writes a file).
mode_t process_umask() {
  static std::once_flag once;
  static mode_t mask = 022;
  std::call_once(once, [] {
    mask = ::umask(022);
    ::umask(mask);
  });
  return mask;
}

std::string errno_text(int e) { return std::strerror(e); }

}  // namespace

std::string sync_parent_directory(const std::string& path) {
  const std::string dir = directory_of(path);
  const int d = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (d < 0) return dir + ": cannot open the directory to sync it: " + errno_text(errno);
  const int rc = ::fsync(d);
  const int e = errno;
  ::close(d);
  // some file systems cannot sync a directory (EINVAL); the rename is then as durable as they make it
  if (rc != 0 && e != EINVAL) return dir + ": cannot sync the directory: " + errno_text(e);
  return "";
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  const mode_t mask = process_umask();
  std::string tmpl = directory_of(path_) + "/." + name_of(path_) + ".tmp.XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  fd_ = ::mkostemp(buf.data(), O_CLOEXEC);
  if (fd_ < 0) {
    const int e = errno;
    error_ = path_ + ": cannot write (cannot create a temporary file in " + directory_of(path_) + ": " +
             errno_text(e) + ")";
    done_ = true;
    return;
  }
  temp_ = buf.data();
  if (::fchmod(fd_, 0666 & ~mask) != 0) fail("cannot set the file mode");
}

AtomicFile::~AtomicFile() { discard(); }

void AtomicFile::fail(const std::string& what) {
  const int e = errno;
  if (error_.empty()) error_ = path_ + ": " + what + ": " + errno_text(e);
  discard();
}

void AtomicFile::discard() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!done_ && !temp_.empty()) ::unlink(temp_.c_str());
  done_ = true;
}

bool AtomicFile::write(std::string_view data) {
  if (done_) return false;
  while (!data.empty()) {
    const ssize_t n = ::write(fd_, data.data(), data.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = EIO;
      fail("write failed");
      return false;
    }
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

std::string AtomicFile::commit() {
  if (done_) return error_.empty() ? path_ + ": already committed" : error_;
  if (::fsync(fd_) != 0) {
    fail("cannot sync the file");
    return error_;
  }
  if (::close(fd_) != 0) {
    fd_ = -1;
    fail("cannot close the file");
    return error_;
  }
  fd_ = -1;
  if (::rename(temp_.c_str(), path_.c_str()) != 0) {
    fail("cannot rename " + temp_ + " to it");
    return error_;
  }
  done_ = true;  // the temporary is the output now
  const std::string err = sync_parent_directory(path_);
  if (!err.empty()) error_ = err;
  return err;
}

std::string write_file_atomically(const std::string& path, std::string_view contents) {
  AtomicFile f(path);
  if (!f.write(contents)) return f.error();
  return f.commit();
}

}  // namespace retro::tools
