#include "dshumanoid/ds/lpv_ds_io.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "dshumanoid/io/yaml_checks.hpp"

#include "dshumanoid/io/file_not_found.hpp"

namespace dshumanoid {
namespace {

namespace fs = std::filesystem;

// Above this, a "count" in a file is taken as corrupt rather than allocated.
constexpr double kMaxCount = 1e6;

// ---------------------------------------------------------------- numbers

// Locale-independent, exact (std::from_chars); the whole token must be a finite number.
bool parse_number(const std::string& token, double& value) {
  const char* first = token.data();
  const char* last = token.data() + token.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  const auto [ptr, ec] = std::from_chars(first, last, value);
  return ec == std::errc() && ptr == last && std::isfinite(value);
}

// 17 significant digits: parse_number(format_number(v)) == v for every finite double.
std::string format_number(double v) {
  char buf[40];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 17);
  return std::string(buf, res.ptr);
}

std::string format_fixed6(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, 6);
  return std::string(buf, res.ptr);
}

std::string in_quotes(const std::string& s) { return "'" + s + "'"; }

// A count (K, M) stored as a float ("5.0") or int: must be an integer in [1, kMaxCount].
int as_count(double v, const std::string& where) {
  if (!(v >= 1.0) || v > kMaxCount || v != std::floor(v)) {
    std::ostringstream msg;
    msg << where << " is " << format_number(v) << ", expected a positive integer";
    throw std::invalid_argument(msg.str());
  }
  return static_cast<int>(v);
}

// K*M*M numbers must stay allocatable and inside int arithmetic.
void check_sizes(int K, int M, const std::string& where) {
  if (static_cast<double>(K) * M * M > 1e8)
    throw std::invalid_argument(where + ": K = " + std::to_string(K) + ", M = " + std::to_string(M) +
                                " is implausibly large (K*M*M > 1e8 numbers)");
}

std::string scalar_string(const YAML::Node& n, const std::string& where) {
  if (!n.IsScalar()) throw std::invalid_argument(where + ": expected a string");
  return n.Scalar();
}

// Priors of the original formats: each > 0, then divided by their sum (kept as prior_scale).
void normalise_priors(LpvDsParameters& p, const std::string& where) {
  for (Eigen::Index k = 0; k < p.priors.size(); ++k)
    if (!(p.priors[k] > 0.0))
      throw std::invalid_argument(where + ": priors[" + std::to_string(k) + "] is " + format_number(p.priors[k]) +
                                  ", expected > 0");
  p.prior_scale = p.priors.sum();
  p.priors /= p.prior_scale;
}

// ---------------------------------------------------------------- text folder

struct TextTable {
  std::vector<std::vector<double>> rows;  // non-empty lines
  std::vector<int> lines;                 // 1-based line number of each row
  size_t count() const {
    size_t n = 0;
    for (const auto& r : rows) n += r.size();
    return n;
  }
  std::vector<double> flat() const {
    std::vector<double> out;
    for (const auto& r : rows) out.insert(out.end(), r.begin(), r.end());
    return out;
  }
};

TextTable read_table(const fs::path& folder, const std::string& file, const std::string& source,
                     const std::string& expected) {
  const fs::path path = folder / file;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw FileNotFound(source + ": missing file " + in_quotes(file) + " (expected " + expected + ")");
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(source + ": cannot read file " + in_quotes(file));
  TextTable table;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream tokens(line);
    std::string token;
    std::vector<double> row;
    while (tokens >> token) {
      double v = 0.0;
      if (!parse_number(token, v)) {
        std::ostringstream msg;
        msg << source << ": file " << in_quotes(file) << " line " << line_no << ", entry " << row.size() + 1
            << ": malformed number " << in_quotes(token) << " (expected a finite decimal number)";
        throw std::invalid_argument(msg.str());
      }
      row.push_back(v);
    }
    if (!row.empty()) {
      table.rows.push_back(std::move(row));
      table.lines.push_back(line_no);
    }
  }
  return table;
}

Eigen::VectorXd table_vector(const TextTable& t, size_t n, const std::string& file, const std::string& source,
                             const std::string& expected) {
  if (t.count() != n) {
    std::ostringstream msg;
    msg << source << ": file " << in_quotes(file) << " holds " << t.count() << " numbers, expected " << expected;
    throw std::invalid_argument(msg.str());
  }
  const std::vector<double> flat = t.flat();
  return Eigen::Map<const Eigen::VectorXd>(flat.data(), static_cast<Eigen::Index>(n));
}

// rows x cols, line by line.
Eigen::MatrixXd table_matrix(const TextTable& t, int rows, int cols, const std::string& file,
                             const std::string& source, const std::string& expected) {
  if (static_cast<int>(t.rows.size()) != rows) {
    std::ostringstream msg;
    msg << source << ": file " << in_quotes(file) << " has " << t.rows.size() << " rows, expected " << expected;
    throw std::invalid_argument(msg.str());
  }
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i) {
    if (static_cast<int>(t.rows[i].size()) != cols) {
      std::ostringstream msg;
      msg << source << ": file " << in_quotes(file) << " line " << t.lines[i] << " has " << t.rows[i].size()
          << " numbers, expected " << cols << " (" << expected << ")";
      throw std::invalid_argument(msg.str());
    }
    for (int j = 0; j < cols; ++j) m(i, j) = t.rows[i][j];
  }
  return m;
}

std::string folder_name(const fs::path& folder) {
  fs::path p = folder;
  if (!p.has_filename()) p = p.parent_path();  // "models/name/" -> "models/name"
  return p.filename().string();
}

// ---------------------------------------------------------------- YAML helpers

std::string yaml_where(const std::string& source, const std::string& field, const YAML::Node& node) {
  std::string s = source + ": field " + in_quotes(field);
  if (!node.IsDefined()) return s;  // a missing key: yaml-cpp's invalid node has no mark
  const YAML::Mark mark = node.Mark();
  if (!mark.is_null()) s += " (line " + std::to_string(mark.line + 1) + ")";
  return s;
}

YAML::Node load_yaml_file(const std::string& path, const std::string& source) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw std::invalid_argument(source + ": is a directory, not a YAML file");
  if (!fs::is_regular_file(path, ec)) throw FileNotFound(source + ": no such file");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    std::ostringstream msg;
    msg << source << ": not valid YAML";
    if (!e.mark.is_null()) msg << " (line " << e.mark.line + 1 << ", column " << e.mark.column + 1 << ")";
    msg << ": " << e.msg;
    throw std::invalid_argument(msg.str());
  }
  if (!root.IsMap()) throw std::invalid_argument(source + ": expected a YAML mapping of fields at the top level");
  reject_duplicate_keys(root, source);
  return root;
}

YAML::Node required(const YAML::Node& map, const std::string& key, const std::string& source,
                    const std::string& expected) {
  const YAML::Node n = map[key];
  if (!n) throw std::invalid_argument(source + ": missing field " + in_quotes(key) + " (expected " + expected + ")");
  return n;
}

double yaml_number(const YAML::Node& n, const std::string& where) {
  if (!n.IsScalar()) throw std::invalid_argument(where + ": expected a number, found a " +
                                                 (n.IsSequence() ? "list" : n.IsMap() ? "mapping" : "null"));
  double v = 0.0;
  if (!parse_number(n.Scalar(), v))
    throw std::invalid_argument(where + ": malformed number " + in_quotes(n.Scalar()) + " (expected a finite number)");
  return v;
}

// A flat list of numbers; count checked when expected_count >= 0.
std::vector<double> yaml_numbers(const YAML::Node& n, const std::string& source, const std::string& field,
                                 long expected_count, const std::string& expected) {
  const std::string where = yaml_where(source, field, n);
  if (!n.IsSequence()) throw std::invalid_argument(where + ": expected a list of numbers (" + expected + ")");
  std::vector<double> out;
  out.reserve(n.size());
  for (size_t i = 0; i < n.size(); ++i) out.push_back(yaml_number(n[i], where + " entry " + std::to_string(i)));
  if (expected_count >= 0 && static_cast<long>(out.size()) != expected_count) {
    std::ostringstream msg;
    msg << where << ": holds " << out.size() << " numbers, expected " << expected;
    throw std::invalid_argument(msg.str());
  }
  return out;
}

Eigen::VectorXd yaml_vector(const YAML::Node& n, const std::string& source, const std::string& field, int size,
                            const std::string& expected) {
  const std::vector<double> v = yaml_numbers(n, source, field, size, expected);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), size);
}

// A list of `rows` lists of `cols` numbers.
Eigen::MatrixXd yaml_matrix(const YAML::Node& n, const std::string& source, const std::string& field, int rows,
                            int cols) {
  const std::string where = yaml_where(source, field, n);
  const std::string expected =
      std::to_string(rows) + " rows of " + std::to_string(cols) + " numbers (a list of rows)";
  if (!n.IsSequence()) throw std::invalid_argument(where + ": expected " + expected);
  if (static_cast<int>(n.size()) != rows) {
    std::ostringstream msg;
    msg << where << ": has " << n.size() << " rows, expected " << expected;
    throw std::invalid_argument(msg.str());
  }
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i) {
    const Eigen::VectorXd r =
        yaml_vector(n[i], source, field + "[" + std::to_string(i) + "]", cols, std::to_string(cols) + " numbers");
    m.row(i) = r.transpose();
  }
  return m;
}

// ---------------------------------------------------------------- readers on a parsed YAML root

// A positive count (K or M) read from a YAML key, errors naming the file and key.
int yaml_count(const YAML::Node& root, const char* key, const std::string& source, const char* what) {
  const std::string where = yaml_where(source, key, root[key]);
  return as_count(yaml_number(required(root, key, source, what), where), where);
}

LpvDsParameters ds_opt_from_yaml(const YAML::Node& root, const std::string& path, const std::string& source) {
  LpvDsParameters p;
  const int K = yaml_count(root, "K", source, "the number of Gaussians");
  const int M = yaml_count(root, "M", source, "the state dimension");
  check_sizes(K, M, source);
  const std::string kk = "K = " + std::to_string(K), mm = "M = " + std::to_string(M);
  p.name = root["name"] && !root["name"].IsNull() ? scalar_string(root["name"], yaml_where(source, "name", root["name"]))
                                                  : fs::path(path).stem().string();
  p.priors = yaml_vector(required(root, "Priors", source, kk + " numbers"), source, "Priors", K, kk + " numbers");
  const std::vector<double> mu = yaml_numbers(required(root, "Mu", source, "K*M numbers"), source, "Mu",
                                              static_cast<long>(K) * M,
                                              "K*M = " + std::to_string(K * M) + " numbers (" + kk + " means of " +
                                                  mm + ")");
  p.mu = Eigen::Map<const Eigen::MatrixXd>(mu.data(), M, K);  // mean k = entries [k*M, (k+1)*M)
  const std::string blocks = "K*M*M = " + std::to_string(K * M * M) + " numbers (" + kk + " blocks of " + mm +
                             " x " + std::to_string(M) + ", column-major)";
  const std::vector<double> sigma =
      yaml_numbers(required(root, "Sigma", source, blocks), source, "Sigma", static_cast<long>(K) * M * M, blocks);
  const std::vector<double> A =
      yaml_numbers(required(root, "A", source, blocks), source, "A", static_cast<long>(K) * M * M, blocks);
  for (int k = 0; k < K; ++k) {
    p.sigma.push_back(Eigen::Map<const Eigen::MatrixXd>(sigma.data() + static_cast<size_t>(k) * M * M, M, M));
    p.A.push_back(Eigen::Map<const Eigen::MatrixXd>(A.data() + static_cast<size_t>(k) * M * M, M, M));
  }
  p.attractor = yaml_vector(required(root, "attractor", source, mm + " numbers"), source, "attractor", M,
                            mm + " numbers");
  if (root["x0_all"] && !root["x0_all"].IsNull()) {
    const std::vector<double> x0 = yaml_numbers(root["x0_all"], source, "x0_all", -1, "start points of M numbers");
    if (x0.size() % M != 0) {
      std::ostringstream msg;
      msg << yaml_where(source, "x0_all", root["x0_all"]) << ": holds " << x0.size()
          << " numbers, expected a multiple of " << mm << " (start points of M numbers each)";
      throw std::invalid_argument(msg.str());
    }
    const Eigen::Index n = static_cast<Eigen::Index>(x0.size() / M);
    p.starts = Eigen::Map<const LpvPoints>(x0.data(), n, M);  // point j = entries [j*M, (j+1)*M)
  } else {
    p.starts.resize(0, M);
  }
  if (root["dt"] && !root["dt"].IsNull()) {
    p.dt = yaml_number(root["dt"], yaml_where(source, "dt", root["dt"]));
    if (!(p.dt > 0.0)) throw std::invalid_argument(yaml_where(source, "dt", root["dt"]) + " is " +
                                                   format_number(p.dt) + ", expected > 0");
  }
  // ds-opt learns P but its exports of the original's models leave it out: optional, as M rows of M numbers
  // or M*M numbers column-major (as its Sigma and A)
  const YAML::Node P = root["P"];
  if (P && !P.IsNull()) {
    if (P.IsSequence() && P.size() > 0 && P[0].IsSequence()) {
      p.P = yaml_matrix(P, source, "P", M, M);
    } else {
      const std::vector<double> v = yaml_numbers(P, source, "P", static_cast<long>(M) * M,
                                                 "M*M = " + std::to_string(M * M) + " (column-major)");
      p.P = Eigen::Map<const Eigen::MatrixXd>(v.data(), M, M);
    }
  } else {
    p.P = Eigen::MatrixXd::Identity(M, M);
  }
  normalise_priors(p, source + ": field 'Priors'");
  return p;
}

LpvDsParameters ours_from_yaml(const YAML::Node& root, const std::string& source) {
  static const std::set<std::string> known = {"format", "version", "name",        "M",  "K",          "attractor",
                                              "P",      "priors",  "prior_scale", "dt", "components", "starts"};
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (!known.count(key)) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw std::invalid_argument(source + ": unknown field " + in_quotes(key) + " (known: " + list + ")");
    }
  }
  const YAML::Node fmt = required(root, "format", source, std::string("'") + kLpvDsYamlFormat + "'");
  if (!fmt.IsScalar() || fmt.Scalar() != kLpvDsYamlFormat)
    throw std::invalid_argument(yaml_where(source, "format", fmt) + ": is " +
                                in_quotes(fmt.IsScalar() ? fmt.Scalar() : "?") + ", expected " +
                                in_quotes(kLpvDsYamlFormat));
  const YAML::Node ver = required(root, "version", source, "1");
  const double version = yaml_number(ver, yaml_where(source, "version", ver));
  if (version != std::floor(version) || version < 1 || version > kLpvDsYamlVersion)
    throw std::invalid_argument(yaml_where(source, "version", ver) + ": is " + format_number(version) +
                                ", this reader knows versions 1.." + std::to_string(kLpvDsYamlVersion));
  LpvDsParameters p;
  const int M = yaml_count(root, "M", source, "the state dimension");
  const int K = yaml_count(root, "K", source, "the number of components");
  check_sizes(K, M, source);
  const std::string kk = "K = " + std::to_string(K), mm = "M = " + std::to_string(M);
  if (root["name"] && !root["name"].IsNull())
    p.name = scalar_string(root["name"], yaml_where(source, "name", root["name"]));
  p.attractor = yaml_vector(required(root, "attractor", source, mm + " numbers"), source, "attractor", M,
                            mm + " numbers");
  p.P = root["P"] ? yaml_matrix(root["P"], source, "P", M, M) : Eigen::MatrixXd::Identity(M, M);
  p.priors = yaml_vector(required(root, "priors", source, kk + " numbers"), source, "priors", K, kk + " numbers");
  if (root["prior_scale"]) p.prior_scale = yaml_number(root["prior_scale"], yaml_where(source, "prior_scale", root["prior_scale"]));
  if (root["dt"]) p.dt = yaml_number(root["dt"], yaml_where(source, "dt", root["dt"]));
  const YAML::Node comps = required(root, "components", source, kk + " entries {mu, sigma, A}");
  if (!comps.IsSequence() || static_cast<int>(comps.size()) != K) {
    std::ostringstream msg;
    msg << yaml_where(source, "components", comps) << ": has " << (comps.IsSequence() ? comps.size() : 0)
        << " entries, expected " << kk << " entries {mu, sigma, A}";
    throw std::invalid_argument(msg.str());
  }
  p.mu.resize(M, K);
  for (int k = 0; k < K; ++k) {
    const std::string c = "components[" + std::to_string(k) + "]";
    const YAML::Node node = comps[k];
    if (!node.IsMap()) throw std::invalid_argument(yaml_where(source, c, node) + ": expected a mapping {mu, sigma, A}");
    p.mu.col(k) = yaml_vector(required(node, "mu", source + ": " + c, mm + " numbers"), source, c + ".mu", M,
                              mm + " numbers");
    p.sigma.push_back(yaml_matrix(required(node, "sigma", source + ": " + c, "an M x M matrix"), source,
                                  c + ".sigma", M, M));
    p.A.push_back(yaml_matrix(required(node, "A", source + ": " + c, "an M x M matrix"), source, c + ".A", M, M));
  }
  p.starts.resize(0, M);
  if (root["starts"] && !root["starts"].IsNull()) {
    const YAML::Node s = root["starts"];
    if (!s.IsSequence()) throw std::invalid_argument(yaml_where(source, "starts", s) + ": expected a list of points");
    p.starts = yaml_matrix(s, source, "starts", static_cast<int>(s.size()), M);
  }
  return p;
}

// Adds the source to errors of the LpvDS constructor; P given replaces the stored one.
LpvDS construct(LpvDsParameters p, bool check_stability, const std::string& source,
                const Eigen::MatrixXd* P = nullptr) {
  if (P != nullptr) {
    const Eigen::Index M = p.attractor.size();
    if (P->rows() != M || P->cols() != M)
      throw std::invalid_argument(source + ": P must be M x M = " + std::to_string(M) + " x " + std::to_string(M) +
                                  ", got " + std::to_string(P->rows()) + " x " + std::to_string(P->cols()));
    p.P = *P;
  }
  try {
    return LpvDS(std::move(p), check_stability);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
}

std::string text_source(const std::string& folder) { return "lpvDS text folder " + in_quotes(folder); }
std::string ds_opt_source(const std::string& path) { return "ds-opt YAML " + in_quotes(path); }
std::string ours_source(const std::string& path) { return "LPV-DS YAML " + in_quotes(path); }

// ---------------------------------------------------------------- writers

std::ofstream open_for_writing(const fs::path& path) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write " + in_quotes(path.string()) + (ec ? ": " + ec.message() : ""));
  return out;
}

void finish(std::ofstream& out, const fs::path& path) {
  out.close();
  if (!out) throw std::runtime_error("writing " + in_quotes(path.string()) + " failed");
}

std::string yaml_quoted(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\x%02x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  return out + "\"";
}

template <typename Vec>
std::string yaml_list(const Vec& v) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + format_number(v[i]);
  return s + "]";
}

std::string yaml_rows(const Eigen::MatrixXd& m) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < m.rows(); ++i) s += (i ? ", " : "") + yaml_list(Eigen::VectorXd(m.row(i).transpose()));
  return s + "]";
}

void write_rows(std::ostream& out, const Eigen::MatrixXd& m) {
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) out << (j ? " " : "") << format_number(m(i, j));
    out << "\n";
  }
}

}  // namespace

// ---------------------------------------------------------------- public

LpvDsParameters read_lpv_ds_text_folder(const std::string& folder_str) {
  const fs::path folder(folder_str);
  const std::string source = text_source(folder_str);
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw FileNotFound(source + ": no such folder");
  const TextTable dims = read_table(folder, "dimensions", source, "2 numbers: K then M");
  if (dims.count() != 2) {
    std::ostringstream msg;
    msg << source << ": file 'dimensions' holds " << dims.count() << " numbers, expected 2 (K then M)";
    throw std::invalid_argument(msg.str());
  }
  const std::vector<double> km = dims.flat();
  const int K = as_count(km[0], source + ": file 'dimensions' K (first number)");
  const int M = as_count(km[1], source + ": file 'dimensions' M (second number)");
  check_sizes(K, M, source + ": file 'dimensions'");
  const std::string kk = "K = " + std::to_string(K), mm = "M = " + std::to_string(M);
  const std::string from_dims = " (file 'dimensions' says " + kk + ", " + mm + ")";

  LpvDsParameters p;
  p.name = folder_name(folder);
  const std::string e_priors = kk + " numbers" + from_dims;
  p.priors = table_vector(read_table(folder, "Priors", source, e_priors), K, "Priors", source, e_priors);
  const std::string e_mu = mm + " rows of " + kk + " numbers, column k = mean k" + from_dims;
  p.mu = table_matrix(read_table(folder, "Mu", source, e_mu), M, K, "Mu", source, e_mu);
  const std::string e_blocks = "K*M = " + std::to_string(K * M) + " rows of " + mm + " numbers: " + kk +
                               " stacked M x M blocks" + from_dims;
  const Eigen::MatrixXd S = table_matrix(read_table(folder, "Sigma", source, e_blocks), K * M, M, "Sigma", source,
                                         e_blocks);
  const Eigen::MatrixXd A = table_matrix(read_table(folder, "A_k", source, e_blocks), K * M, M, "A_k", source,
                                         e_blocks);
  for (int k = 0; k < K; ++k) {
    p.sigma.push_back(S.middleRows(k * M, M));
    p.A.push_back(A.middleRows(k * M, M));
  }
  const std::string e_att = mm + " numbers" + from_dims;
  p.attractor = table_vector(read_table(folder, "attractor", source, e_att), M, "attractor", source, e_att);
  if (fs::exists(folder / "P", ec)) {
    const std::string e_p = mm + " rows of " + mm + " numbers (the Lyapunov matrix)" + from_dims;
    p.P = table_matrix(read_table(folder, "P", source, e_p), M, M, "P", source, e_p);
  }
  p.starts.resize(0, M);
  normalise_priors(p, source + ": file 'Priors'");
  return p;
}

LpvDsParameters read_lpv_ds_ds_opt_yaml(const std::string& path) {
  const std::string source = ds_opt_source(path);
  return ds_opt_from_yaml(load_yaml_file(path, source), path, source);
}

LpvDsParameters read_lpv_ds_yaml(const std::string& path) {
  const std::string source = ours_source(path);
  return ours_from_yaml(load_yaml_file(path, source), source);
}

LpvDS load_lpv_ds_text_folder(const std::string& folder, bool check_stability) {
  return construct(read_lpv_ds_text_folder(folder), check_stability, text_source(folder));
}

LpvDS load_lpv_ds_ds_opt_yaml(const std::string& path, bool check_stability) {
  return construct(read_lpv_ds_ds_opt_yaml(path), check_stability, ds_opt_source(path));
}

LpvDS load_lpv_ds_yaml(const std::string& path, bool check_stability) {
  return construct(read_lpv_ds_yaml(path), check_stability, ours_source(path));
}

LpvDS load_lpv_ds(const std::string& path, bool check_stability, const Eigen::MatrixXd* P) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return construct(read_lpv_ds_text_folder(path), check_stability, text_source(path), P);
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (!fs::exists(path, ec))
    throw FileNotFound("LPV-DS model " + in_quotes(path) + ": no such file or folder");
  if (ext != ".yml" && ext != ".yaml")
    throw std::invalid_argument("LPV-DS model " + in_quotes(path) +
                                ": expected a text folder (lpvDS-lib) or a .yml/.yaml file, found extension " +
                                in_quotes(ext));
  const std::string generic = "LPV-DS YAML " + in_quotes(path);
  const YAML::Node root = load_yaml_file(path, generic);
  if (root["format"]) return construct(ours_from_yaml(root, ours_source(path)), check_stability, ours_source(path), P);
  if (root["Priors"])
    return construct(ds_opt_from_yaml(root, path, ds_opt_source(path)), check_stability, ds_opt_source(path), P);
  throw std::invalid_argument(generic + ": neither our format (field 'format: " + std::string(kLpvDsYamlFormat) +
                              "') nor a ds-opt export (field 'Priors')");
}

void save_lpv_ds_yaml(const LpvDS& ds, const std::string& path_str) {
  const fs::path path(path_str);
  std::ofstream out = open_for_writing(path);
  const LpvDsParameters& p = ds.parameters();
  out << "# LPV-DS (eq. 19): x_dot = sum_k gamma_k(x) A_k (x - attractor), gamma_k = Gaussian posteriors.\n"
      << "# Matrices are lists of rows; priors sum to 1 (prior_scale = their sum in the original file).\n";
  out << "format: " << kLpvDsYamlFormat << "\n";
  out << "version: " << kLpvDsYamlVersion << "\n";
  out << "name: " << yaml_quoted(p.name) << "\n";
  out << "M: " << ds.M() << "\n";
  out << "K: " << ds.K() << "\n";
  out << "attractor: " << yaml_list(p.attractor) << "\n";
  out << "P: " << yaml_rows(p.P) << "\n";
  out << "priors: " << yaml_list(p.priors) << "\n";
  out << "prior_scale: " << format_number(p.prior_scale) << "\n";
  out << "dt: " << format_number(p.dt) << "\n";
  out << "components:\n";
  for (int k = 0; k < ds.K(); ++k) {
    out << "  - mu: " << yaml_list(Eigen::VectorXd(p.mu.col(k))) << "\n";
    out << "    sigma: " << yaml_rows(p.sigma[k]) << "\n";
    out << "    A: " << yaml_rows(p.A[k]) << "\n";
  }
  out << "starts: " << yaml_rows(Eigen::MatrixXd(p.starts)) << "\n";
  finish(out, path);
}

void export_lpv_ds_text_folder(const LpvDS& ds, const std::string& folder_str) {
  const fs::path folder(folder_str);
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (!fs::is_directory(folder, ec))
    throw std::runtime_error("cannot create the folder " + in_quotes(folder_str) + (ec ? ": " + ec.message() : ""));
  const LpvDsParameters& p = ds.parameters();
  const int K = ds.K(), M = ds.M();
  auto write = [&](const std::string& file, auto&& body) {
    const fs::path path = folder / file;
    std::ofstream out = open_for_writing(path);
    body(out);
    finish(out, path);
  };
  // As the original: K then M, one per line, 6 decimals.
  write("dimensions", [&](std::ostream& o) { o << format_fixed6(K) << "\n" << format_fixed6(M) << "\n"; });
  write("Priors", [&](std::ostream& o) { write_rows(o, (p.priors * p.prior_scale).transpose()); });
  write("Mu", [&](std::ostream& o) { write_rows(o, p.mu); });
  write("Sigma", [&](std::ostream& o) {
    for (int k = 0; k < K; ++k) write_rows(o, p.sigma[k]);
  });
  write("A_k", [&](std::ostream& o) {
    for (int k = 0; k < K; ++k) write_rows(o, p.A[k]);
  });
  write("attractor", [&](std::ostream& o) { write_rows(o, p.attractor); });
  const fs::path p_file = folder / "P";
  if (!p.P.isIdentity(0.0)) {
    write("P", [&](std::ostream& o) { write_rows(o, p.P); });
  } else if (fs::exists(p_file, ec)) {
    fs::remove(p_file, ec);  // a stale P of a previous export would change the model
  }
}

}  // namespace dshumanoid
