#include "proto/curve_keys.hpp"

#include <sys/stat.h>
#include <zmq.h>

#include <fstream>
#include <sstream>

namespace sai::proto {

Result<CurveKeyPair> generate_curve_keypair() {
  char pub[41] = {}, sec[41] = {};
  if (zmq_curve_keypair(pub, sec) != 0) {
    return make_error(ErrorCode::kUnsupported,
                      "zmq_curve_keypair failed: libzmq was built without CURVE (libsodium); "
                      "install Debian's libzmq5");
  }
  return CurveKeyPair{pub, sec};
}

Result<void> write_curve_keypair(const CurveKeyPair& kp, const std::filesystem::path& prefix) {
  std::error_code ec;
  if (prefix.has_parent_path()) std::filesystem::create_directories(prefix.parent_path(), ec);
  const std::string pubf = prefix.string() + ".pub", secf = prefix.string() + ".key";
  {
    std::ofstream s(secf, std::ios::trunc);
    if (!s) return make_error(ErrorCode::kIo, "cannot write " + secf + "; check the directory");
    s << kp.secret_key << "\n";
  }
  ::chmod(secf.c_str(), 0600);
  std::ofstream p(pubf, std::ios::trunc);
  if (!p) return make_error(ErrorCode::kIo, "cannot write " + pubf + "; check the directory");
  p << kp.public_key << "\n";
  return {};
}

Result<std::string> read_curve_key(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) {
    return make_error(ErrorCode::kNotFound, "cannot read key file " + file.string() +
                                                "; make one with `saictl keygen PREFIX`");
  }
  std::string k;
  in >> k;
  if (k.size() != 40) {
    return make_error(ErrorCode::kParse, file.string() + ": expected a 40-character Z85 CURVE key, got " +
                                             std::to_string(k.size()) + " characters");
  }
  unsigned char bin[32];
  if (zmq_z85_decode(bin, k.c_str()) == nullptr) {
    return make_error(ErrorCode::kParse, file.string() + ": not a valid Z85 key");
  }
  return k;
}

Result<std::string> curve_public_of(const std::string& secret_z85) {
  char pub[41] = {};
  if (secret_z85.size() != 40 || zmq_curve_public(pub, secret_z85.c_str()) != 0) {
    return make_error(ErrorCode::kParse, "not a valid Z85 CURVE secret key");
  }
  return std::string(pub);
}

Result<std::vector<std::string>> read_public_keys(const std::filesystem::path& dir) {
  std::vector<std::string> keys;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    return make_error(ErrorCode::kNotFound, "allowlist directory " + dir.string() +
                                                " does not exist; put the clients' .pub files there");
  }
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".pub") continue;
    auto k = read_curve_key(e.path());
    if (!k) return std::unexpected(k.error());
    keys.push_back(*k);
  }
  return keys;
}

}  // namespace sai::proto
