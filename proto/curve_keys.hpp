// CURVE key files shared by sai-host and the clients: Z85 text (40 characters), one key per
// file. NAME.key holds the secret key, NAME.pub the public key (saictl keygen writes both).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "shared/error.hpp"

namespace sai::proto {

struct CurveKeyPair {
  std::string public_key;  // Z85, 40 chars
  std::string secret_key;  // Z85, 40 chars
};

Result<CurveKeyPair> generate_curve_keypair();
// Writes PREFIX.pub and PREFIX.key (mode 0600).
Result<void> write_curve_keypair(const CurveKeyPair& kp, const std::filesystem::path& prefix);
// Reads one Z85 key (40 characters, surrounding whitespace ignored).
Result<std::string> read_curve_key(const std::filesystem::path& file);
// The public key of a Z85 secret key.
Result<std::string> curve_public_of(const std::string& secret_z85);
// Every *.pub in `dir`.
Result<std::vector<std::string>> read_public_keys(const std::filesystem::path& dir);

}  // namespace sai::proto
