#pragma once
// LPV-DS model files. Three formats are read, two written:
//
// (a) lpvDS-lib text folder (the original C++ library; ds-opt writes it): a folder of
//     whitespace-separated text files
//       dimensions  2 numbers: K then M (the examples hold e.g. "6.000000\n2.000000" for K = 6
//                   Gaussians in M = 2 dimensions; some write-ups say "M K": the files say K first)
//       Priors      K numbers
//       Mu          M rows of K numbers (column k = mu_k)
//       Sigma       K stacked M x M blocks (K*M rows of M numbers), block k = Sigma_k
//       A_k         same layout, block k = A_k, rows of the block = rows of A_k
//       attractor   M numbers
//       P           (optional, our extension, written only when P != I) M rows of M numbers
//     The name is the folder's name.
// (b) ds-opt's YAML export: name, K, M (written as floats, "5.0"), Priors (K), Mu (K*M: K vectors
//     of M), Sigma and A (K*M*M: each M x M block flattened COLUMN-major, MATLAB's A(:); checked
//     against the text files of the same model, whose A_k rows are the matrix rows), attractor (M),
//     optional x0_all (demonstration start points, M numbers each, i.e. MATLAB's M x n matrix
//     flattened column-major), dt and P (M rows of M numbers, or M*M numbers column-major).
// (c) our YAML: format tag kLpvDsYamlFormat, version, name, M, K, attractor, P, priors, prior_scale,
//     dt, components [{mu, sigma, A}] (nested lists, matrices as lists of rows), starts (list of
//     points). Numbers are written with 17 significant digits, so a model round-trips exactly.
//
// PRIORS: both original formats store priors that do not sum to 1 (e.g. 0.33 or 0.5: the learning
// code keeps unnormalised cluster weights). gamma_k is invariant to scaling all priors alike, so the
// loaders of (a) and (b) divide them by their sum and keep that sum as LpvDsParameters::prior_scale;
// export_lpv_ds_text_folder multiplies it back. The LpvDS constructor itself (raw parameters)
// still requires priors summing to 1. Our format (c) stores the normalised priors and prior_scale.
//
// Errors: std::invalid_argument naming the folder/file, the field and the expected vs found count
// (missing file, malformed number, wrong count, non-SPD covariance, failed stability check, ...);
// std::runtime_error when a file cannot be written.

#include <string>

#include "dshumanoid/ds/lpv_ds.hpp"

namespace dshumanoid {

inline constexpr const char* kLpvDsYamlFormat = "dshumanoid-lpv-ds";
inline constexpr int kLpvDsYamlVersion = 1;

// ---- parameters only (counts and numbers checked, priors normalised; the model is not validated)
LpvDsParameters read_lpv_ds_text_folder(const std::string& folder);
LpvDsParameters read_lpv_ds_ds_opt_yaml(const std::string& path);
LpvDsParameters read_lpv_ds_yaml(const std::string& path);

// ---- validated models (see the LpvDS constructor for check_stability); errors name the source
LpvDS load_lpv_ds_text_folder(const std::string& folder, bool check_stability = true);
LpvDS load_lpv_ds_ds_opt_yaml(const std::string& path, bool check_stability = true);
LpvDS load_lpv_ds_yaml(const std::string& path, bool check_stability = true);
/// A folder -> text format; a .yml/.yaml file -> our format when it has the `format` tag, else
/// ds-opt's (recognised by its `Priors` field). P (M x M, SPD) given: the Lyapunov matrix the model
/// was learned with, replacing the stored one (ds-opt's exports of the original's models leave it out).
LpvDS load_lpv_ds(const std::string& path, bool check_stability = true, const Eigen::MatrixXd* P = nullptr);

// ---- writers
/// Our YAML format (c); parent folders are created.
void save_lpv_ds_yaml(const LpvDS& ds, const std::string& path);
/// Text folder (a), numbers with 17 significant digits, priors multiplied by prior_scale (the file
/// then holds the original values); the folder is created, existing model files are overwritten.
void export_lpv_ds_text_folder(const LpvDS& ds, const std::string& folder);

}  // namespace dshumanoid
