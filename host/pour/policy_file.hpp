// The PourNet policy file (issue 15 §4): a small versioned binary written by `sai-train export`
// (and at the end of training) and read by sai-host without LibTorch.
//
// Layout (little-endian):
//   8 bytes  magic "SAIPOL1\n"
//   u64      header length H, then H bytes of JSON:
//            {format_version: 1, obs_dim, act_dim, layers: [{in, out, activation}],
//             obs_mean[obs_dim], obs_std[obs_dim], obs_clip, action_scale[act_dim],
//             steps, command, train_config, features (optional)}
//            obs_dim = 12 + the number of `features`: inputs computed from the observations'
//            history by PolicyFeatures (mlp_policy.hpp), appended after the 12-D observation
//   u64      number of weights W, then W float32: for each layer W (out x in, row-major), b (out)
//   u64      FNV-1a 64 of every byte before it
// Load errors name the file and the field (truncated, bad magic, checksum, shape mismatch, NaN).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "shared/error.hpp"

namespace sai::host::pour {

enum class Activation { kTanh, kRelu, kIdentity };

struct PolicyLayer {
  Eigen::MatrixXd weight;  // out x in
  Eigen::VectorXd bias;    // out
  Activation activation = Activation::kTanh;
};

struct PolicyFile {
  static constexpr int kFormatVersion = 1;
  static constexpr int kObsDim = 12;  // §6.5.7
  static constexpr int kActDim = 2;   // rotation speed, translation speed
  std::vector<PolicyLayer> layers;    // the actor's mean network (last layer: kIdentity)
  Eigen::VectorXd obs_mean, obs_std;  // normalisation: clip((o - mean) / std, +-obs_clip)
  double obs_clip = 10.0;
  Eigen::VectorXd action_scale;  // env action = clamp(out, -1, 1) * scale
  long long steps = 0;           // environment steps it was trained for
  std::string command;           // the command line that produced it
  std::string train_config;      // the training config (YAML text)
  // History features appended to the observation (names of kFeatureNames, mlp_policy.hpp);
  // empty: the network sees the 12-D observation alone (files without the field).
  std::vector<std::string> features;

  int obs_dim() const { return kObsDim + static_cast<int>(features.size()); }

  // Checks shapes, finiteness and dimensions; `where` prefixes messages.
  Result<void> validate(const std::string& where) const;
  std::string serialize() const;
  Result<void> save(const std::filesystem::path& file) const;  // atomic
  static Result<PolicyFile> parse(const std::string& bytes, const std::string& where);
  static Result<PolicyFile> load(const std::filesystem::path& file);
};

}  // namespace sai::host::pour
