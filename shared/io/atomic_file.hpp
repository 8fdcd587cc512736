// Atomic file writes (issue 13 §3): every file sai writes (models, calibration, keys, URDF,
// flight dumps, recordings, CSVs, PNGs) goes through AtomicFile. The bytes go to a temporary
// file in the target's folder (created O_CREAT|O_EXCL with the final mode, so there is no umask
// or permission race); every write is checked (short writes, EINTR, ENOSPC, EFBIG), then the
// file is fsync'ed, closed (checked), renamed onto the target and the folder fsync'ed. A reader
// therefore sees the old file or the whole new one, never a half-written one; on any failure
// (or when the AtomicFile is destroyed without commit()) the temporary file is removed and the
// target is untouched.
// Directories: stage_directory() + commit_directory() replace a whole folder (a model set) the
// same way: everything is written into a staging folder beside the target, then swapped in.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "shared/error.hpp"

namespace sai::io {

struct WriteOptions {
  mode_t mode = 0644;     // permissions of the new file (the umask can only remove bits)
  bool overwrite = true;  // false: refuse (kInvalidArgument) when the target exists; race-free
};

class AtomicFile {
 public:
  // Creates the temporary file beside `target` (the folder must exist).
  static Result<AtomicFile> create(const std::filesystem::path& target, WriteOptions options = {});
  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&& other) noexcept;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();  // not committed: the temporary file is removed, the target untouched

  // Appends `data`. After a failed write every later call fails too (the first error is kept).
  Result<void> write(std::string_view data);
  // fsync, close, rename onto the target, fsync the folder. Call once; the file is then closed.
  Result<void> commit();
  // Drops the temporary file (also what the destructor does when commit() was not called).
  void abandon() noexcept;

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& temp_path() const { return temp_; }
  std::size_t bytes_written() const { return bytes_; }

 private:
  AtomicFile() = default;
  int fd_ = -1;
  std::filesystem::path target_;
  std::filesystem::path temp_;
  WriteOptions options_;
  std::size_t bytes_ = 0;
  std::optional<Error> failed_;
};

// The whole of `data` as `target`, atomically (AtomicFile::create + write + commit).
Result<void> write_file_atomic(const std::filesystem::path& target, std::string_view data,
                               WriteOptions options = {});

// fsync of a folder, so that a rename or a new entry in it survives a power cut.
Result<void> fsync_directory(const std::filesystem::path& dir);

// A new, empty staging folder beside `target` (same parent, so the final rename is atomic),
// mode 0700 until commit_directory().
Result<std::filesystem::path> stage_directory(const std::filesystem::path& target);
// Puts `staging` (from stage_directory) in place of `target`: a plain rename when `target` does
// not exist, else an atomic exchange (renameat2 RENAME_EXCHANGE) followed by removal of the old
// folder. The new folder gets mode `mode`. On failure `target` is unchanged and `staging` is
// removed.
Result<void> commit_directory(const std::filesystem::path& staging,
                              const std::filesystem::path& target, mode_t mode = 0755);

}  // namespace sai::io
