// Operator tokens for the web console (issue 19 §3, docs/web.md). A browser session proves it may
// take the operator role with a token that `saictl web-token` makes from sai-host's key folder:
//   token  = "v1." EXPIRY "." NONCE "." MAC
//   EXPIRY = Unix time (s) after which the token is refused, decimal
//   NONCE  = 16 random bytes, hex (names the browser session: its User-Id is "web:" NONCE)
//   MAC    = HMAC-SHA-256 over "sai-web-token-v1." EXPIRY "." NONCE, hex, keyed by
//            BLAKE2b-256(key = server.key's Z85 text, message "sai-web-token-v1")
// so only who can read server.key can make one, and a changed server key invalidates every token.
// Verification compares the MAC in constant time (libsodium). Tokens are bearer secrets: they are
// meant for loopback or an SSH tunnel, like the console itself.
#pragma once

#include <cstdint>
#include <string>

#include "shared/error.hpp"

namespace sai::proto {

// The secret both sides derive from server.key's Z85 text (40 characters).
Result<std::string> web_token_secret(const std::string& server_secret_z85);

struct WebToken {
  std::string text;
  std::string nonce;           // hex, 32 characters
  std::int64_t expires_s = 0;  // Unix time
};

// A new token valid until now_s + ttl_s (ttl_s in (0, 30 days]).
Result<WebToken> make_web_token(const std::string& secret, std::int64_t now_s, double ttl_s);
// The token's nonce and expiry when `text` is a token made with `secret` that has not expired at
// now_s; else an error that says which (malformed, wrong MAC, expired since when).
Result<WebToken> verify_web_token(const std::string& secret, const std::string& text,
                                  std::int64_t now_s);

constexpr double kWebTokenMaxTtlS = 30.0 * 24 * 3600;

}  // namespace sai::proto
