#pragma once
// Every file the tools write whole (sweep tables, traces, plots, tuned configs, GMM parameter files,
// tick CSVs) goes through here, so that a reader never sees half a file and a failure leaves nothing:
//
//   1. a temporary file with a unique name (mkstemp) in the directory of the output, so that two writers
//      of the same output never share a temporary and the rename stays within one file system;
//   2. the content is written and fsynced;
//   3. rename() over the output (atomic: a reader sees the old or the new file, never a mix);
//   4. the directory is fsynced, so that the rename itself survives a crash.
//
// Any failure removes the temporary. The temporary is "<dir>/.<name>.tmp.XXXXXX" (hidden, next to the
// output). The output gets mode 0666 minus the umask, like a file opened with std::ofstream.
#include <string>
#include <string_view>

namespace retro::tools {

// An output being written. Failure modes: every call reports through error() (the first failure, as
// "<path>: <what>: <strerror>"); after a failure, write() and commit() do nothing and the destructor
// removes the temporary. Not copyable; one thread at a time.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Appends to the temporary (handles short writes and EINTR). False once anything failed.
  bool write(std::string_view data);
  // The temporary's path, for a program that writes the file itself (gnuplot's `set output`): what it
  // writes there is what commit() renames. Empty if the temporary could not be created.
  [[nodiscard]] const std::string& temp_path() const { return temp_; }
  // fsync, close, rename over the output, fsync the directory. Empty on success, else the error (the
  // temporary is then removed and the output untouched).
  [[nodiscard]] std::string commit();
  // Drops the temporary (the output untouched).
  void discard();
  [[nodiscard]] const std::string& error() const { return error_; }

 private:
  void fail(const std::string& what);
  std::string path_, temp_, error_;
  int fd_ = -1;
  bool done_ = false;
};

// Writes `contents` to `path` atomically (AtomicFile). Empty on success, else "<path>: <what>: <strerror>".
[[nodiscard]] std::string write_file_atomically(const std::string& path, std::string_view contents);

// fsyncs the directory that holds `path` (after a rename or a create there). Empty on success.
[[nodiscard]] std::string sync_parent_directory(const std::string& path);

}  // namespace retro::tools
