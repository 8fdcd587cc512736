#include "host/pour/policy_file.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "host/pour/mlp_policy.hpp"
#include "shared/io/atomic_file.hpp"

namespace sai::host::pour {
namespace {

constexpr char kMagic[8] = {'S', 'A', 'I', 'P', 'O', 'L', '1', '\n'};

std::uint64_t fnv1a(const char* p, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(p[i]);
    h *= 1099511628211ull;
  }
  return h;
}

void put_u64(std::string& s, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::uint64_t get_u64(const char* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i)
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

const char* activation_name(Activation a) {
  switch (a) {
    case Activation::kTanh:
      return "tanh";
    case Activation::kRelu:
      return "relu";
    case Activation::kIdentity:
      return "identity";
  }
  return "identity";
}

std::unexpected<Error> bad(const std::string& where, const std::string& field,
                           const std::string& what) {
  return make_error(ErrorCode::kParse, where + ": " + field + ": " + what);
}

std::vector<double> to_vec(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

}  // namespace

Result<void> PolicyFile::validate(const std::string& where) const {
  if (layers.empty()) return bad(where, "layers", "no layers");
  for (std::size_t i = 0; i < features.size(); ++i) {
    const std::string f = "features[" + std::to_string(i) + "]";
    if (feature_index(features[i]) < 0) {
      std::string known;
      for (const char* n : kFeatureNames) known += (known.empty() ? "" : ", ") + std::string(n);
      return bad(where, f, "unknown feature '" + features[i] + "' (" + known + ")");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (features[j] == features[i]) return bad(where, f, "'" + features[i] + "' twice");
    }
  }
  const Eigen::Index dim = obs_dim();
  Eigen::Index in = dim;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    const std::string f = "layers[" + std::to_string(i) + "]";
    if (l.weight.cols() != in) {
      return bad(
          where, f + ".in",
          "expected " + std::to_string(in) + " inputs, got " + std::to_string(l.weight.cols()));
    }
    if (l.bias.size() != l.weight.rows() || l.weight.rows() < 1) {
      return bad(where, f + ".out",
                 "bias has " + std::to_string(l.bias.size()) + " entries for " +
                     std::to_string(l.weight.rows()) + " outputs");
    }
    if (!l.weight.allFinite() || !l.bias.allFinite()) return bad(where, f, "NaN or Inf weight");
    in = l.weight.rows();
  }
  if (in != kActDim) {
    return bad(where, "layers[-1].out",
               "the policy must output " + std::to_string(kActDim) + " actions, got " +
                   std::to_string(in));
  }
  if (obs_mean.size() != dim || !obs_mean.allFinite()) {
    return bad(where, "obs_mean", "expected " + std::to_string(dim) + " finite numbers");
  }
  if (obs_std.size() != dim || !obs_std.allFinite() || (obs_std.array() <= 0.0).any()) {
    return bad(where, "obs_std", "expected " + std::to_string(dim) + " positive numbers");
  }
  if (!(obs_clip > 0.0 && std::isfinite(obs_clip))) return bad(where, "obs_clip", "must be > 0");
  if (action_scale.size() != kActDim || !action_scale.allFinite() ||
      (action_scale.array() <= 0.0).any()) {
    return bad(where, "action_scale", "expected " + std::to_string(kActDim) + " positive numbers");
  }
  return {};
}

std::string PolicyFile::serialize() const {
  nlohmann::json h;
  h["format_version"] = kFormatVersion;
  h["obs_dim"] = obs_dim();
  h["act_dim"] = kActDim;
  nlohmann::json ls = nlohmann::json::array();
  std::size_t count = 0;
  for (const auto& l : layers) {
    ls.push_back({{"in", l.weight.cols()},
                  {"out", l.weight.rows()},
                  {"activation", activation_name(l.activation)}});
    count += static_cast<std::size_t>(l.weight.size() + l.bias.size());
  }
  h["layers"] = ls;
  h["obs_mean"] = to_vec(obs_mean);
  h["obs_std"] = to_vec(obs_std);
  h["obs_clip"] = obs_clip;
  h["action_scale"] = to_vec(action_scale);
  h["steps"] = steps;
  h["command"] = command;
  h["train_config"] = train_config;
  if (!features.empty()) h["features"] = features;
  const std::string js = h.dump();
  std::string out(kMagic, sizeof(kMagic));
  put_u64(out, js.size());
  out += js;
  put_u64(out, count);
  for (const auto& l : layers) {
    for (Eigen::Index r = 0; r < l.weight.rows(); ++r) {
      for (Eigen::Index c = 0; c < l.weight.cols(); ++c) {
        const float f = static_cast<float>(l.weight(r, c));
        char b[4];
        std::memcpy(b, &f, 4);
        out.append(b, 4);
      }
    }
    for (Eigen::Index r = 0; r < l.bias.size(); ++r) {
      const float f = static_cast<float>(l.bias(r));
      char b[4];
      std::memcpy(b, &f, 4);
      out.append(b, 4);
    }
  }
  put_u64(out, fnv1a(out.data(), out.size()));
  return out;
}

Result<void> PolicyFile::save(const std::filesystem::path& file) const {
  auto v = validate(file.string());
  if (!v) return v;
  return io::write_file_atomic(file, serialize());
}

Result<PolicyFile> PolicyFile::parse(const std::string& s, const std::string& where) {
  if (s.size() < sizeof(kMagic) + 8 || std::memcmp(s.data(), kMagic, sizeof(kMagic)) != 0) {
    return bad(where, "magic", "not a PourNet policy file (expected it to start with SAIPOL1)");
  }
  if (s.size() < sizeof(kMagic) + 8 + 8 + 8) return bad(where, "header", "file truncated");
  const std::uint64_t stored = get_u64(s.data() + s.size() - 8);
  const std::uint64_t hlen = get_u64(s.data() + 8);
  if (hlen > s.size() - 32) {
    return bad(where, "header",
               "file truncated (header of " + std::to_string(hlen) + " bytes, file of " +
                   std::to_string(s.size()) + ")");
  }
  nlohmann::json h;
  try {
    h = nlohmann::json::parse(s.begin() + 16, s.begin() + 16 + static_cast<long>(hlen));
  } catch (const std::exception& e) {
    return bad(where, "header", std::string("malformed JSON: ") + e.what());
  }
  const std::size_t wpos = 16 + hlen;
  const std::uint64_t count = get_u64(s.data() + wpos);
  if (count > (s.size() - wpos - 16) / 4 || wpos + 8 + count * 4 + 8 != s.size()) {
    return bad(where, "weights",
               "file truncated or padded: " + std::to_string(count) + " weights announced, " +
                   std::to_string((s.size() - wpos - 16) / 4) + " present");
  }
  if (fnv1a(s.data(), s.size() - 8) != stored) {
    return bad(where, "checksum", "FNV-1a checksum mismatch: the file is corrupted");
  }
  PolicyFile p;
  try {
    const int ver = h.at("format_version").get<int>();
    if (ver != kFormatVersion) {
      return bad(where, "format_version",
                 "version " + std::to_string(ver) + " is not supported (this build reads " +
                     std::to_string(kFormatVersion) + ")");
    }
    if (h.contains("features")) p.features = h.at("features").get<std::vector<std::string>>();
    if (h.at("obs_dim").get<int>() != p.obs_dim()) {
      return bad(where, "obs_dim",
                 "expected " + std::to_string(p.obs_dim()) + " (12 + " +
                     std::to_string(p.features.size()) + " features), got " +
                     std::to_string(h.at("obs_dim").get<int>()));
    }
    if (h.at("act_dim").get<int>() != kActDim) {
      return bad(where, "act_dim",
                 "expected " + std::to_string(kActDim) + ", got " +
                     std::to_string(h.at("act_dim").get<int>()));
    }
    auto vec = [&](const char* key) {
      const auto v = h.at(key).get<std::vector<double>>();
      return Eigen::VectorXd(
          Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<long>(v.size())));
    };
    p.obs_mean = vec("obs_mean");
    p.obs_std = vec("obs_std");
    p.obs_clip = h.at("obs_clip").get<double>();
    p.action_scale = vec("action_scale");
    p.steps = h.at("steps").get<long long>();
    p.command = h.at("command").get<std::string>();
    p.train_config = h.at("train_config").get<std::string>();
    std::size_t used = 0;
    const char* w = s.data() + wpos + 8;
    auto next = [&]() {
      float f;
      std::memcpy(&f, w + 4 * used, 4);
      ++used;
      return static_cast<double>(f);
    };
    const auto& ls = h.at("layers");
    for (std::size_t i = 0; i < ls.size(); ++i) {
      const long in = ls[i].at("in").get<long>(), out = ls[i].at("out").get<long>();
      const std::string act = ls[i].at("activation").get<std::string>();
      const std::string f = "layers[" + std::to_string(i) + "]";
      if (in < 1 || out < 1 || in > 4096 || out > 4096) {
        return bad(
            where, f,
            "sizes must be in [1, 4096], got " + std::to_string(in) + " x " + std::to_string(out));
      }
      if (used + static_cast<std::size_t>(in * out + out) > count) {
        return bad(
            where, f,
            "more weights declared by the layers than stored (" + std::to_string(count) + ")");
      }
      PolicyLayer l;
      if (act == "tanh")
        l.activation = Activation::kTanh;
      else if (act == "relu")
        l.activation = Activation::kRelu;
      else if (act == "identity")
        l.activation = Activation::kIdentity;
      else
        return bad(where, f + ".activation", "unknown '" + act + "' (tanh, relu, identity)");
      l.weight.resize(out, in);
      l.bias.resize(out);
      for (long r = 0; r < out; ++r)
        for (long c = 0; c < in; ++c) l.weight(r, c) = next();
      for (long r = 0; r < out; ++r) l.bias(r) = next();
      p.layers.push_back(std::move(l));
    }
    if (used != count) {
      return bad(where, "weights",
                 std::to_string(count) + " stored, the layers use " + std::to_string(used));
    }
  } catch (const nlohmann::json::exception& e) {
    return bad(where, "header", std::string("missing or mistyped field: ") + e.what());
  }
  auto v = p.validate(where);
  if (!v) return std::unexpected(v.error());
  return p;
}

Result<PolicyFile> PolicyFile::load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    return make_error(ErrorCode::kNotFound,
                      file.string() +
                          ": cannot open the policy file (train one with `sai-train` "
                          "or use config/policies/pournet.policy)");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), file.string());
}

}  // namespace sai::host::pour
