#include "proto/curve_keys.hpp"

#include <sys/stat.h>
#include <zmq.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "shared/io/atomic_file.hpp"

namespace sai::proto {

namespace fs = std::filesystem;

Result<CurveKeyPair> generate_curve_keypair() {
  char pub[41] = {}, sec[41] = {};
  if (zmq_curve_keypair(pub, sec) != 0) {
    return make_error(ErrorCode::kUnsupported,
                      "zmq_curve_keypair failed: libzmq was built without CURVE (libsodium); "
                      "install Debian's libzmq5");
  }
  return CurveKeyPair{pub, sec};
}

namespace {

// Creates the missing folders of `dir` with mode 0700.
Result<void> make_private_dirs(const fs::path& dir) {
  if (dir.empty()) return {};
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return {};
  if (auto up = make_private_dirs(dir.parent_path()); !up) return up;
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) {
    return make_error(ErrorCode::kIo, "cannot create the keys folder '" + dir.string() +
                                          "': " + std::strerror(errno));
  }
  return {};
}

}  // namespace

Result<void> write_curve_keypair(const CurveKeyPair& kp, const fs::path& prefix, bool force) {
  if (prefix.empty() || !prefix.has_filename()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "key prefix '" + prefix.string() + "' names no file; e.g. keys/server");
  }
  const fs::path pubf = prefix.string() + ".pub", secf = prefix.string() + ".key";
  if (!force) {
    std::error_code ec;
    for (const auto& f : {secf, pubf}) {
      if (fs::exists(fs::symlink_status(f, ec))) {
        return make_error(ErrorCode::kInvalidArgument,
                          f.string() +
                              " exists; refusing to overwrite a key (a lost secret key "
                              "locks its owner out); pass --force to replace the pair");
      }
    }
  }
  if (auto d = make_private_dirs(prefix.parent_path()); !d) return d;
  if (auto s = io::write_file_atomic(secf, kp.secret_key + "\n", {0600, force}); !s) {
    return make_error(s.error().code, "secret key: " + s.error().message);
  }
  if (auto p = io::write_file_atomic(pubf, kp.public_key + "\n", {0644, force}); !p) {
    return make_error(p.error().code, "public key: " + p.error().message);
  }
  return {};
}

Result<std::string> read_curve_key(const fs::path& file) {
  std::ifstream in(file);
  if (!in) {
    return make_error(ErrorCode::kNotFound, "cannot read key file " + file.string() +
                                                "; make one with `saictl keygen PREFIX`");
  }
  std::string k;
  in >> k;
  if (k.size() != 40) {
    return make_error(ErrorCode::kParse, file.string() +
                                             ": expected a 40-character Z85 CURVE key, got " +
                                             std::to_string(k.size()) + " characters");
  }
  unsigned char bin[32];
  if (zmq_z85_decode(bin, k.c_str()) == nullptr) {
    return make_error(ErrorCode::kParse, file.string() + ": not a valid Z85 key");
  }
  return k;
}

Result<std::string> read_curve_secret_key(const fs::path& file) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) {
    return make_error(ErrorCode::kNotFound, "cannot read secret key file " + file.string() + ": " +
                                                std::strerror(errno) +
                                                "; make one with `saictl keygen PREFIX`");
  }
  if (!S_ISREG(st.st_mode)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "secret key " + file.string() + " is not a regular file");
  }
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof(mode), "%03o", static_cast<unsigned>(st.st_mode & 0777));
    return make_error(ErrorCode::kPermission,
                      "secret key " + file.string() + " has mode " + mode +
                          ": group or others may read it, so it must be taken as known; run "
                          "`chmod 600 " +
                          file.string() +
                          "` (and make a new key pair if others may have copied it)");
  }
  return read_curve_key(file);
}

Result<std::string> curve_public_of(const std::string& secret_z85) {
  char pub[41] = {};
  if (secret_z85.size() != 40 || zmq_curve_public(pub, secret_z85.c_str()) != 0) {
    return make_error(ErrorCode::kParse, "not a valid Z85 CURVE secret key");
  }
  return std::string(pub);
}

Result<std::vector<std::string>> read_public_keys(const fs::path& dir) {
  std::vector<std::string> keys;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return make_error(ErrorCode::kNotFound,
                      "allowlist directory " + dir.string() +
                          " does not exist; put the clients' .pub files there");
  }
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".pub" || !e.is_regular_file(ec)) continue;
    auto k = read_curve_key(e.path());
    if (!k) return std::unexpected(k.error());
    keys.push_back(*k);
  }
  return keys;
}

Result<fs::path> default_keys_dir() {
  const char* e = std::getenv("SAI_KEYS_DIR");
  if (e != nullptr && *e != '\0') return fs::path(e);
  const char* h = std::getenv("HOME");
  if (h != nullptr && *h != '\0') return fs::path(h) / ".config/sai/keys";
  return make_error(ErrorCode::kNotFound,
                    "no keys folder: neither SAI_KEYS_DIR nor HOME is set (the current folder is "
                    "never used); pass --keys DIR or set SAI_KEYS_DIR");
}

}  // namespace sai::proto
