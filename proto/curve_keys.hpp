// CURVE key files shared by sai-host, sai-rt and the clients: Z85 text (40 characters), one key
// per file. NAME.key holds the secret key, NAME.pub the public key (saictl keygen writes both).
// Secret key files are created with mode 0600 from the start (O_CREAT|O_EXCL, no umask race),
// written atomically, never overwritten unless asked (`force`), and refused when group or world
// readable (read_curve_secret_key).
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
// Writes PREFIX.key (mode 0600) and PREFIX.pub (0644), each atomically. Missing folders are
// created with mode 0700. Without `force`, an existing PREFIX.key or PREFIX.pub is an error and
// nothing is written.
Result<void> write_curve_keypair(const CurveKeyPair& kp, const std::filesystem::path& prefix,
                                 bool force = false);
// Reads one Z85 key (40 characters, surrounding whitespace ignored).
Result<std::string> read_curve_key(const std::filesystem::path& file);
// Reads a secret key: as read_curve_key, but refuses a file that is not a regular file or that
// group or others may read or write (the error names the `chmod 600 FILE` to run).
Result<std::string> read_curve_secret_key(const std::filesystem::path& file);
// The public key of a Z85 secret key.
Result<std::string> curve_public_of(const std::string& secret_z85);
// Every *.pub in `dir`.
Result<std::vector<std::string>> read_public_keys(const std::filesystem::path& dir);

// The default keys folder: $SAI_KEYS_DIR, else $HOME/.config/sai/keys; an error when neither
// is set (never the current folder).
Result<std::filesystem::path> default_keys_dir();

}  // namespace sai::proto
