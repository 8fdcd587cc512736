#include "proto/web_token.hpp"

#include <sodium.h>

#include <charconv>
#include <cmath>
#include <vector>

namespace sai::proto {

namespace {

constexpr const char* kLabel = "sai-web-token-v1";

bool sodium_ready() {
  static const bool ok = sodium_init() >= 0;
  return ok;
}

std::string hex(const unsigned char* p, std::size_t n) {
  std::string out(2 * n + 1, '\0');
  sodium_bin2hex(out.data(), out.size(), p, n);
  out.resize(2 * n);
  return out;
}

std::string signed_part(std::int64_t expires_s, const std::string& nonce) {
  return std::string(kLabel) + "." + std::to_string(expires_s) + "." + nonce;
}

std::string mac_hex(const std::string& secret, const std::string& msg) {
  unsigned char mac[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_state st;
  crypto_auth_hmacsha256_init(&st, reinterpret_cast<const unsigned char*>(secret.data()),
                              secret.size());
  crypto_auth_hmacsha256_update(&st, reinterpret_cast<const unsigned char*>(msg.data()),
                                msg.size());
  crypto_auth_hmacsha256_final(&st, mac);
  return hex(mac, sizeof(mac));
}

bool is_hex(const std::string& s, std::size_t n) {
  if (s.size() != n) return false;
  for (char c : s) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

}  // namespace

Result<std::string> web_token_secret(const std::string& server_secret_z85) {
  if (!sodium_ready()) return make_error(ErrorCode::kInternal, "libsodium failed to initialise");
  if (server_secret_z85.size() != 40) {
    return make_error(ErrorCode::kInvalidArgument,
                      "web token secret: server.key must hold a 40-character Z85 key, got " +
                          std::to_string(server_secret_z85.size()) + " characters");
  }
  unsigned char key[32];
  crypto_generichash(key, sizeof(key), reinterpret_cast<const unsigned char*>(kLabel),
                     std::char_traits<char>::length(kLabel),
                     reinterpret_cast<const unsigned char*>(server_secret_z85.data()),
                     server_secret_z85.size());
  std::string out(reinterpret_cast<const char*>(key), sizeof(key));
  sodium_memzero(key, sizeof(key));
  return out;
}

Result<WebToken> make_web_token(const std::string& secret, std::int64_t now_s, double ttl_s) {
  if (!sodium_ready()) return make_error(ErrorCode::kInternal, "libsodium failed to initialise");
  if (secret.size() != 32) {
    return make_error(ErrorCode::kInvalidArgument, "web token: the secret must be 32 bytes");
  }
  if (!std::isfinite(ttl_s) || ttl_s <= 0.0 || ttl_s > kWebTokenMaxTtlS) {
    return make_error(ErrorCode::kInvalidArgument, "web token: --ttl " + std::to_string(ttl_s) +
                                                       " s is not in (0, 2592000] (30 days)");
  }
  unsigned char nonce[16];
  randombytes_buf(nonce, sizeof(nonce));
  WebToken t;
  t.nonce = hex(nonce, sizeof(nonce));
  t.expires_s = now_s + static_cast<std::int64_t>(std::ceil(ttl_s));
  t.text = "v1." + std::to_string(t.expires_s) + "." + t.nonce + "." +
           mac_hex(secret, signed_part(t.expires_s, t.nonce));
  return t;
}

Result<WebToken> verify_web_token(const std::string& secret, const std::string& text,
                                  std::int64_t now_s) {
  if (!sodium_ready()) return make_error(ErrorCode::kInternal, "libsodium failed to initialise");
  if (secret.size() != 32) {
    return make_error(ErrorCode::kInvalidArgument, "web token: the secret must be 32 bytes");
  }
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (parts.size() < 5) {
    const auto dot = text.find('.', start);
    parts.push_back(text.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (parts.size() != 4 || parts[0] != "v1") {
    return make_error(ErrorCode::kParse,
                      "web token: not a v1 token (v1.EXPIRY.NONCE.MAC); make one with `saictl "
                      "web-token`");
  }
  std::int64_t expires = 0;
  const auto& e = parts[1];
  const auto [end, ec] = std::from_chars(e.data(), e.data() + e.size(), expires);
  if (e.empty() || ec != std::errc{} || end != e.data() + e.size() || expires <= 0) {
    return make_error(ErrorCode::kParse,
                      "web token: the expiry field '" + e.substr(0, 20) + "' is not a Unix time");
  }
  if (!is_hex(parts[2], 32) || !is_hex(parts[3], 2 * crypto_auth_hmacsha256_BYTES)) {
    return make_error(ErrorCode::kParse,
                      "web token: the nonce must be 32 and the MAC 64 lowercase hex digits");
  }
  const std::string want = mac_hex(secret, signed_part(expires, parts[2]));
  // Constant time: the comparison does not stop at the first differing byte.
  if (sodium_memcmp(want.data(), parts[3].data(), want.size()) != 0) {
    return make_error(ErrorCode::kPermission,
                      "web token: wrong MAC (not made with this sai-host's server.key, or "
                      "altered); make a new one with `saictl web-token`");
  }
  if (now_s >= expires) {
    return make_error(ErrorCode::kPermission, "web token: expired " +
                                                  std::to_string(now_s - expires) +
                                                  " s ago; make a new one with `saictl web-token`");
  }
  return WebToken{text, parts[2], expires};
}

}  // namespace sai::proto
