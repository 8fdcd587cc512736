#include "shared/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <random>

namespace sai::io {

namespace fs = std::filesystem;

namespace {

std::string errno_text(int e) { return std::strerror(e); }

Error io_error(const std::string& what, const fs::path& p, int e) {
  std::string hint;
  if (e == ENOSPC || e == EDQUOT)
    hint = "; free some space on that filesystem";
  else if (e == EFBIG)
    hint = "; the file is larger than allowed (ulimit -f / filesystem limit)";
  else if (e == EACCES || e == EPERM || e == EROFS)
    hint = "; choose a writable folder";
  else if (e == ENOENT)
    hint = "; create the folder first";
  return Error{ErrorCode::kIo, what + " '" + p.string() + "': " + errno_text(e) + hint};
}

// A name for the temporary file beside `target` that no other writer uses.
std::string temp_name(const fs::path& target) {
  static std::atomic<std::uint64_t> counter{0};
  thread_local std::mt19937_64 rng(std::random_device{}() ^
                                   (static_cast<std::uint64_t>(::getpid()) << 32));
  char suffix[48];
  std::snprintf(suffix, sizeof(suffix), ".tmp-%d-%llu-%08llx", static_cast<int>(::getpid()),
                static_cast<unsigned long long>(counter.fetch_add(1)),
                static_cast<unsigned long long>(rng() & 0xffffffffULL));
  return "." + target.filename().string() + suffix;
}

fs::path parent_of(const fs::path& p) {
  return p.has_parent_path() ? p.parent_path() : fs::path(".");
}

}  // namespace

Result<AtomicFile> AtomicFile::create(const fs::path& target, WriteOptions options) {
  if (target.empty() || !target.has_filename()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "cannot write '" + target.string() + "': not a file name");
  }
  if (!options.overwrite) {
    struct stat st {};
    if (::lstat(target.c_str(), &st) == 0) {
      return make_error(ErrorCode::kInvalidArgument,
                        "'" + target.string() +
                            "' exists; refusing to overwrite it (remove it, "
                            "or ask for an overwrite, e.g. --force)");
    }
  }
  AtomicFile f;
  f.target_ = target;
  f.options_ = options;
  const fs::path dir = parent_of(target);
  for (int attempt = 0; attempt < 100; ++attempt) {
    f.temp_ = dir / temp_name(target);
    f.fd_ = ::open(f.temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, options.mode);
    if (f.fd_ >= 0) return f;
    if (errno != EEXIST) {
      const int e = errno;
      f.temp_.clear();
      return std::unexpected(io_error("cannot create a file in", dir, e));
    }
  }
  f.temp_.clear();
  return make_error(ErrorCode::kIo, "cannot create a temporary file in '" + dir.string() + "'");
}

AtomicFile::AtomicFile(AtomicFile&& o) noexcept
    : fd_(o.fd_),
      target_(std::move(o.target_)),
      temp_(std::move(o.temp_)),
      options_(o.options_),
      bytes_(o.bytes_),
      failed_(std::move(o.failed_)) {
  o.fd_ = -1;
  o.temp_.clear();
}

AtomicFile& AtomicFile::operator=(AtomicFile&& o) noexcept {
  if (this != &o) {
    abandon();
    fd_ = o.fd_;
    target_ = std::move(o.target_);
    temp_ = std::move(o.temp_);
    options_ = o.options_;
    bytes_ = o.bytes_;
    failed_ = std::move(o.failed_);
    o.fd_ = -1;
    o.temp_.clear();
  }
  return *this;
}

AtomicFile::~AtomicFile() { abandon(); }

void AtomicFile::abandon() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!temp_.empty()) {
    ::unlink(temp_.c_str());
    temp_.clear();
  }
}

Result<void> AtomicFile::write(std::string_view data) {
  if (failed_) return std::unexpected(*failed_);
  if (fd_ < 0) {
    return make_error(ErrorCode::kInternal, "write to '" + target_.string() + "' after commit");
  }
  const char* p = data.data();
  std::size_t left = data.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      failed_ = io_error("write to", target_, errno);
      return std::unexpected(*failed_);
    }
    if (n == 0) {
      failed_ = io_error("write to", target_, EIO);
      return std::unexpected(*failed_);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
    bytes_ += static_cast<std::size_t>(n);
  }
  return {};
}

Result<void> AtomicFile::commit() {
  if (failed_) {
    abandon();
    return std::unexpected(*failed_);
  }
  if (fd_ < 0) {
    return make_error(ErrorCode::kInternal, "'" + target_.string() + "' committed twice");
  }
  if (::fsync(fd_) != 0) {
    const int e = errno;
    abandon();
    return std::unexpected(io_error("fsync of", target_, e));
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const int e = errno;
    abandon();
    return std::unexpected(io_error("close of", target_, e));
  }
  if (options_.overwrite) {
    if (std::rename(temp_.c_str(), target_.c_str()) != 0) {
      const int e = errno;
      abandon();
      return std::unexpected(io_error("cannot rename the new file onto", target_, e));
    }
  } else {
    // No overwrite, race-free: the rename fails if the target appeared meanwhile.
    int rc = ::renameat2(AT_FDCWD, temp_.c_str(), AT_FDCWD, target_.c_str(), RENAME_NOREPLACE);
    if (rc != 0 && (errno == EINVAL || errno == ENOSYS)) {
      rc = ::link(temp_.c_str(), target_.c_str());  // filesystems without RENAME_NOREPLACE
      if (rc == 0) ::unlink(temp_.c_str());
    }
    if (rc != 0) {
      const int e = errno;
      abandon();
      if (e == EEXIST) {
        return make_error(ErrorCode::kInvalidArgument,
                          "'" + target_.string() + "' exists; refusing to overwrite it");
      }
      return std::unexpected(io_error("cannot move the new file to", target_, e));
    }
  }
  temp_.clear();
  return fsync_directory(parent_of(target_));
}

Result<void> write_file_atomic(const fs::path& target, std::string_view data,
                               WriteOptions options) {
  auto f = AtomicFile::create(target, options);
  if (!f) return std::unexpected(f.error());
  if (auto w = f->write(data); !w) return w;
  return f->commit();
}

Result<void> fsync_directory(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return std::unexpected(io_error("cannot open folder", dir, errno));
  const int rc = ::fsync(fd);
  const int e = errno;
  ::close(fd);
  // Some filesystems cannot fsync a folder (EINVAL); the data itself is already synced.
  if (rc != 0 && e != EINVAL) return std::unexpected(io_error("fsync of folder", dir, e));
  return {};
}

Result<fs::path> stage_directory(const fs::path& target) {
  if (target.empty() || !target.has_filename()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "'" + target.string() + "' is not a folder name (no trailing /)");
  }
  const fs::path dir = parent_of(target);
  for (int attempt = 0; attempt < 100; ++attempt) {
    const fs::path p = dir / temp_name(target);
    if (::mkdir(p.c_str(), 0700) == 0) return p;
    if (errno != EEXIST) return std::unexpected(io_error("cannot create a folder in", dir, errno));
  }
  return make_error(ErrorCode::kIo, "cannot create a staging folder in '" + dir.string() + "'");
}

Result<void> commit_directory(const fs::path& staging, const fs::path& target, mode_t mode) {
  auto fail = [&](Error e) -> Result<void> {
    std::error_code ec;
    fs::remove_all(staging, ec);
    return std::unexpected(std::move(e));
  };
  if (auto s = fsync_directory(staging); !s) return fail(s.error());
  if (::chmod(staging.c_str(), mode) != 0) return fail(io_error("chmod of", staging, errno));
  struct stat st {};
  if (::lstat(target.c_str(), &st) != 0) {
    if (errno != ENOENT) return fail(io_error("cannot inspect", target, errno));
    if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, target.c_str(), RENAME_NOREPLACE) != 0 &&
        !((errno == EINVAL || errno == ENOSYS) &&
          std::rename(staging.c_str(), target.c_str()) == 0)) {
      return fail(io_error("cannot move the new folder to", target, errno));
    }
    return fsync_directory(parent_of(target));
  }
  if (!S_ISDIR(st.st_mode)) {
    return fail(
        Error{ErrorCode::kInvalidArgument, "'" + target.string() + "' exists and is not a folder"});
  }
  if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) != 0) {
    if (errno != EINVAL && errno != ENOSYS) {
      return fail(io_error("cannot swap the new folder in for", target, errno));
    }
    // No RENAME_EXCHANGE on this filesystem: move the old folder aside, then the new one in.
    const fs::path old = parent_of(target) / temp_name(target);
    if (std::rename(target.c_str(), old.c_str()) != 0) {
      return fail(io_error("cannot move the old folder aside", target, errno));
    }
    if (std::rename(staging.c_str(), target.c_str()) != 0) {
      const int e = errno;
      std::rename(old.c_str(), target.c_str());
      return fail(io_error("cannot move the new folder to", target, e));
    }
    std::error_code ec;
    fs::remove_all(old, ec);
    return fsync_directory(parent_of(target));
  }
  // `staging` now names the old folder.
  std::error_code ec;
  fs::remove_all(staging, ec);
  return fsync_directory(parent_of(target));
}

}  // namespace sai::io
