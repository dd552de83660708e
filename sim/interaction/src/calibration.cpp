#include "eti/interaction/calibration.hpp"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "eti/common/atomic_file.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"

namespace eti::interaction {
eti::geometry::Pose RigidFit::pose() const {
  eti::geometry::Pose pose;
  pose.orientation = Eigen::Quaterniond(rotation).normalized();
  pose.position = translation_m;
  return pose;
}

RigidFit fit_rigid_transform(const std::vector<PointPair>& pairs) {
  if (pairs.size() < 3) throw eti::Error(fmt::format("calibration needs at least 3 point pairs, got {}", pairs.size()));
  for (std::size_t i = 0; i < pairs.size(); ++i)
    if (!pairs[i].device_m.allFinite() || !pairs[i].world_m.allFinite())
      throw eti::Error(fmt::format("calibration: point pair {} is not finite", i + 1));

  const double n = static_cast<double>(pairs.size());
  Eigen::Vector3d device_centroid = Eigen::Vector3d::Zero(), world_centroid = Eigen::Vector3d::Zero();
  for (const PointPair& pair : pairs) {
    device_centroid += pair.device_m;
    world_centroid += pair.world_m;
  }
  device_centroid /= n;
  world_centroid /= n;

  // Collinear (or coincident) device points leave the rotation about their line free: the centred points' second
  // singular value vanishes relative to the first.
  Eigen::MatrixXd centred(3, pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i)
    centred.col(static_cast<Eigen::Index>(i)) = pairs[i].device_m - device_centroid;
  const Eigen::JacobiSVD<Eigen::MatrixXd> spread(centred);
  const Eigen::VectorXd sigma = spread.singularValues();
  if (!(sigma(0) > 0.0) || sigma(1) <= 1e-9 * sigma(0))
    throw eti::Error("calibration: the device points are collinear (or coincide); the rotation is undetermined");

  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const PointPair& pair : pairs)
    covariance += (pair.device_m - device_centroid) * (pair.world_m - world_centroid).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  // Reflection fix: flip the axis of the smallest singular value when V U^T is a reflection.
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
  correction(2, 2) = (v * u.transpose()).determinant() < 0.0 ? -1.0 : 1.0;

  RigidFit fit;
  fit.rotation = v * correction * u.transpose();
  fit.translation_m = world_centroid - fit.rotation * device_centroid;
  fit.pair_count = pairs.size();
  double sum_squared = 0.0;
  for (const PointPair& pair : pairs) {
    const double residual = (fit.rotation * pair.device_m + fit.translation_m - pair.world_m).norm();
    sum_squared += residual * residual;
    fit.max_residual_m = std::max(fit.max_residual_m, residual);
  }
  fit.rms_residual_m = std::sqrt(sum_squared / n);
  return fit;
}

namespace {
// Far beyond any tracking volume, and small enough that squared distances stay finite.
constexpr double kMaxCoordinateM = 1e3;

bool parse_number(const std::string& field, double& value) {
  std::size_t begin = field.find_first_not_of(" \t\r");
  std::size_t end = field.find_last_not_of(" \t\r");
  if (begin == std::string::npos) return false;
  const std::string trimmed = field.substr(begin, end - begin + 1);
  char* parse_end = nullptr;
  errno = 0;
  value = std::strtod(trimmed.c_str(), &parse_end);
  return errno == 0 && parse_end == trimmed.c_str() + trimmed.size() && std::isfinite(value);
}

// A header names columns: none of its fields reads as a number (not even nan or inf).
bool any_number_like(const std::vector<std::string>& fields) {
  for (const std::string& field : fields) {
    const std::size_t begin = field.find_first_not_of(" \t\r");
    if (begin == std::string::npos) continue;
    char* parse_end = nullptr;
    std::strtod(field.c_str() + begin, &parse_end);
    if (parse_end != field.c_str() + begin) return true;
  }
  return false;
}

// A line of spaces, or a comment: its first field starts with '#'.
bool is_blank_or_comment(const eti::CsvRecord& record) {
  const std::string& first = record.fields.front();
  const std::size_t begin = first.find_first_not_of(" \t");
  if (begin == std::string::npos) return record.fields.size() == 1;
  return first[begin] == '#';
}

std::string joined(const std::vector<std::string>& fields) {
  std::string text;
  for (std::size_t i = 0; i < fields.size(); ++i) text += (i > 0 ? "," : "") + fields[i];
  return text;
}
}  // namespace

std::vector<PointPair> parse_point_pairs_csv(const std::string& text, const std::string& source) {
  std::vector<PointPair> pairs;
  bool seen_content = false;
  for (const eti::CsvRecord& record : eti::parse_csv_records(text, source)) {
    if (is_blank_or_comment(record)) continue;
    const std::vector<std::string>& fields = record.fields;
    double values[6];
    bool numeric = fields.size() == 6;
    for (std::size_t i = 0; numeric && i < 6; ++i) numeric = parse_number(fields[i], values[i]);
    const bool first_content = !seen_content;
    seen_content = true;
    if (!numeric) {
      if (first_content && fields.size() == 6 && !any_number_like(fields)) continue;  // header row
      throw eti::Error(fmt::format("{}:{}: expected 6 numbers (device x,y,z, world x,y,z), got '{}'", source,
                                   record.line, joined(fields)));
    }
    for (double value : values)
      if (std::abs(value) > kMaxCoordinateM)
        throw eti::Error(fmt::format("{}:{}: coordinate {:g} m is beyond the +-{:g} m a tracker can report", source,
                                     record.line, value, kMaxCoordinateM));
    pairs.push_back(
        {Eigen::Vector3d(values[0], values[1], values[2]), Eigen::Vector3d(values[3], values[4], values[5])});
  }
  return pairs;
}

std::vector<PointPair> read_point_pairs_csv(const std::string& path) {
  return parse_point_pairs_csv(eti::read_text_file(path), path);
}
}  // namespace eti::interaction
