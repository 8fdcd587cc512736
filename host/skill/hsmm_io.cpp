#include "host/skill/hsmm_io.hpp"

#include <iomanip>
#include <sstream>

#include "shared/config/yaml_util.hpp"
#include "shared/io/atomic_file.hpp"

namespace sai::host::skill {
namespace {

std::string fmt(double v, int digits = 17) {
  std::ostringstream os;
  os << std::setprecision(digits) << v;
  return os.str();
}

void write_vector(std::ostream& os, const Eigen::VectorXd& v, int digits = 17) {
  os << "[";
  for (int i = 0; i < v.size(); ++i) os << (i ? ", " : "") << fmt(v(i), digits);
  os << "]";
}

Result<Eigen::VectorXd> read_vector(const config::Node& parent, const std::string& key, int n) {
  auto node = parent.child(key);
  if (!node) return std::unexpected(node.error());
  auto values = node->as_doubles();
  if (!values) return std::unexpected(values.error());
  if (n >= 0 && static_cast<int>(values->size()) != n) {
    return std::unexpected(node->error(
        ErrorCode::kParse, "expected " + std::to_string(n) + " numbers, got " +
                               std::to_string(values->size()) + "; re-train the model"));
  }
  return Eigen::Map<const Eigen::VectorXd>(values->data(), static_cast<int>(values->size()));
}

Result<std::vector<Eigen::VectorXd>> read_rows(const config::Node& parent, const std::string& key,
                                               int rows, int cols) {
  auto node = parent.child(key);
  if (!node) return std::unexpected(node.error());
  if (!node->is_sequence() || static_cast<int>(node->size()) != rows) {
    return std::unexpected(
        node->error(ErrorCode::kParse,
                    "expected a list of " + std::to_string(rows) + " rows; re-train the model"));
  }
  std::vector<Eigen::VectorXd> out;
  for (int r = 0; r < rows; ++r) {
    auto row = node->at(r);
    if (!row) return std::unexpected(row.error());
    auto values = row->as_doubles();
    if (!values) return std::unexpected(values.error());
    if (static_cast<int>(values->size()) != cols) {
      return std::unexpected(row->error(
          ErrorCode::kParse,
          "expected " + std::to_string(cols) + " numbers, got " + std::to_string(values->size())));
    }
    out.emplace_back(Eigen::Map<const Eigen::VectorXd>(values->data(), cols));
  }
  return out;
}

}  // namespace

Result<void> save_hsmm(const HsmmModel& model, const std::filesystem::path& file) {
  auto ok = model.validate();
  if (!ok) return std::unexpected(ok.error());
  std::ostringstream os;
  os << "# sai HSMM skill model (docs/skills.md)\n";
  os << "format: sai-hsmm-1\n";
  os << "name: \"" << model.name << "\"\n";
  os << "position_dim: " << model.position_dim << "\n";
  os << "dt: " << fmt(model.dt) << "\n";
  os << "states: " << model.states() << "\n";
  os << "origin: ";
  write_vector(os, model.origin);
  os << "\npriors: ";
  write_vector(os, model.priors);
  os << "\ntransitions:\n";
  for (int i = 0; i < model.states(); ++i) {
    os << "  - ";
    write_vector(os, model.transitions.row(i).transpose());
    os << "\n";
  }
  os << "means:\n";
  for (const auto& mu : model.means) {
    os << "  - ";
    write_vector(os, mu);
    os << "\n";
  }
  os << "covariances:  # row-major\n";
  for (const auto& c : model.covariances) {
    Eigen::MatrixXd ct = c.transpose();
    os << "  - ";
    write_vector(os, Eigen::Map<const Eigen::VectorXd>(ct.data(), ct.size()));
    os << "\n";
  }
  os << "duration_means: ";
  write_vector(os, model.duration_means);
  os << "\nduration_stddevs: ";
  write_vector(os, model.duration_stddevs);
  os << "\nemission_dof: " << fmt(model.emission_dof) << "  # 0 = Gaussian, > 0 = Student-t\n";
  if (!model.templates.empty()) {
    // 10 significant digits: 1e-9 of a letter's size, and a third of the file size of 17.
    os << "templates:  # training demonstrations minus their first sample, row-major points\n";
    for (const auto& t : model.templates) {
      const Eigen::MatrixXd tt = t.transpose();
      os << "  - ";
      write_vector(os, Eigen::Map<const Eigen::VectorXd>(tt.data(), tt.size()), 10);
      os << "\n";
    }
  }
  auto w = io::write_file_atomic(file, os.str());
  if (!w) {
    return make_error(w.error().code, "model file: " + w.error().message +
                                          " (check that the folder exists and is writable)");
  }
  return {};
}

Result<HsmmModel> load_hsmm(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  if (!root->is_map()) {
    return std::unexpected(
        root->error(ErrorCode::kParse, "not an HSMM model file (expected a map)"));
  }
  auto keys = root->expect_keys({"format", "name", "position_dim", "dt", "states", "origin",
                                 "priors", "transitions", "means", "covariances", "duration_means",
                                 "duration_stddevs", "emission_dof", "templates"});
  if (!keys) return std::unexpected(keys.error());
  auto format = root->required_string("format");
  if (!format) return std::unexpected(format.error());
  if (*format != "sai-hsmm-1") {
    return std::unexpected(root->error(ErrorCode::kParse, "format: expected 'sai-hsmm-1', got '" +
                                                              *format + "'; re-train the model"));
  }
  HsmmModel m;
  auto name = root->required_string("name");
  auto pd = root->required_int("position_dim");
  auto dt = root->required_double("dt");
  auto k = root->required_int("states");
  if (!name) return std::unexpected(name.error());
  if (!pd) return std::unexpected(pd.error());
  if (!dt) return std::unexpected(dt.error());
  if (!k) return std::unexpected(k.error());
  if (*k < 1 || *k > 50 || (*pd != 2 && *pd != 3)) {
    return std::unexpected(
        root->error(ErrorCode::kParse, "states must be 1..50 and position_dim 2 or 3"));
  }
  m.name = *name;
  m.position_dim = *pd;
  m.dt = *dt;
  const int dim = 2 * *pd;
  auto origin = read_vector(*root, "origin", *pd);
  auto priors = read_vector(*root, "priors", *k);
  auto trans = read_rows(*root, "transitions", *k, *k);
  auto means = read_rows(*root, "means", *k, dim);
  auto covs = read_rows(*root, "covariances", *k, dim * dim);
  auto dm = read_vector(*root, "duration_means", *k);
  auto ds = read_vector(*root, "duration_stddevs", *k);
  if (!origin) return std::unexpected(origin.error());
  if (!priors) return std::unexpected(priors.error());
  if (!trans) return std::unexpected(trans.error());
  if (!means) return std::unexpected(means.error());
  if (!covs) return std::unexpected(covs.error());
  if (!dm) return std::unexpected(dm.error());
  if (!ds) return std::unexpected(ds.error());
  m.origin = *origin;
  m.priors = *priors;
  m.transitions.resize(*k, *k);
  for (int i = 0; i < *k; ++i) m.transitions.row(i) = (*trans)[i].transpose();
  m.means = *means;
  for (const auto& c : *covs) {
    Eigen::MatrixXd cm = Eigen::Map<const Eigen::MatrixXd>(c.data(), dim, dim).transpose();
    m.covariances.push_back(cm);
  }
  m.duration_means = *dm;
  m.duration_stddevs = *ds;
  auto dof = root->get_double("emission_dof", 0.0);  // optional: older files are Gaussian
  if (!dof) return std::unexpected(dof.error());
  m.emission_dof = *dof;
  if (root->has("templates")) {  // optional: older files have none
    auto list = root->child("templates");
    if (!list) return std::unexpected(list.error());
    if (!list->is_sequence()) {
      return std::unexpected(list->error(ErrorCode::kParse, "expected a list of demonstrations"));
    }
    for (int n = 0; n < static_cast<int>(list->size()); ++n) {
      auto row = list->at(n);
      if (!row) return std::unexpected(row.error());
      auto values = row->as_doubles();
      if (!values) return std::unexpected(values.error());
      if (values->empty() || values->size() % *pd != 0) {
        return std::unexpected(row->error(
            ErrorCode::kParse, "expected a non-empty multiple of " + std::to_string(*pd) +
                                   " numbers, got " + std::to_string(values->size())));
      }
      const int len = static_cast<int>(values->size()) / *pd;
      m.templates.push_back(
          Eigen::Map<const Eigen::MatrixXd>(values->data(), *pd, len).transpose());
    }
  }
  auto ok = m.validate();
  if (!ok) {
    return make_error(ErrorCode::kParse, file.string() + ": " + ok.error().message);
  }
  return m;
}

}  // namespace sai::host::skill
