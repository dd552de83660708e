#include "eti/replay/logged_trial.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/trial_log.hpp"

namespace eti::render {
namespace {
template <typename T>
std::vector<T> read_rows(hid_t file, const std::string& path, size_t frames, size_t columns, const std::string& log) {
  if (!h5::is_dataset(file, path)) return {};
  std::vector<hsize_t> shape;
  std::vector<T> data = h5::read_dataset<T>(file, path, &shape);
  const size_t expected_columns = columns == 1 ? 1 : columns;
  if (shape.empty() || shape[0] != frames || (columns > 1 && (shape.size() != 2 || shape[1] != expected_columns)))
    throw Error(fmt::format("{}: {} has shape that is not [{}{}]", log, path, frames,
                            columns > 1 ? fmt::format(", {}", columns) : ""));
  return data;
}

std::vector<Eigen::Vector3d> as_points(const std::vector<double>& flat) {
  std::vector<Eigen::Vector3d> points(flat.size() / 3);
  for (size_t i = 0; i < points.size(); ++i) points[i] = Eigen::Vector3d(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]);
  return points;
}
}  // namespace

size_t LoggedTrial::frame_at(double t) const {
  if (time_s.empty()) throw Error("trial log has no frames");
  const auto after = std::upper_bound(time_s.begin(), time_s.end(), t + 1e-9);
  return after == time_s.begin() ? 0 : static_cast<size_t>(after - time_s.begin()) - 1;
}

LoggedTrial read_logged_trial(const std::filesystem::path& path) {
  const std::string name = path.string();
  h5::Handle handle = schema::open_trial_log(path);
  const hid_t file = handle.get();
  LoggedTrial trial;
  try {
    h5::Handle meta = h5::open_group(file, "meta");
    trial.trial_id = h5::read_string_attribute(meta.get(), "trial_id");
    trial.subject_id = h5::read_string_attribute(meta.get(), "subject_id");
    trial.session_id = h5::read_string_attribute(meta.get(), "session_id");
    trial.condition = h5::read_string_attribute(meta.get(), "condition");
    trial.dt_s = h5::read_double_attribute(meta.get(), "dt_s");
    trial.scene_text = h5::read_string_dataset(file, "scene/text");
    trial.time_s = h5::read_dataset<double>(file, "frames/time_s");
  } catch (const Error& error) {
    throw Error(fmt::format("{}: not a complete trial log: {}", name, error.what()));
  }
  const size_t frames = trial.time_s.size();
  if (frames == 0) throw Error(fmt::format("{}: the log has no frames", name));
  trial.head_angle_rad = read_rows<double>(file, "frames/controls/head_angle_rad", frames, 1, name);
  trial.jaw_angle_rad = read_rows<double>(file, "frames/controls/jaw_angle_rad", frames, 1, name);
  trial.table_angle_rad = read_rows<double>(file, "frames/controls/table_angle_rad", frames, 1, name);
  if (h5::is_group(file, "frames/instruments")) {
    h5::Handle group = h5::open_group(file, "frames/instruments");
    for (const std::string& instrument : h5::list_children(group.get())) {
      const std::string base = "frames/instruments/" + instrument;
      const auto position = read_rows<double>(file, base + "/kinematic_position_m", frames, 3, name);
      const auto orientation = read_rows<double>(file, base + "/kinematic_orientation_wxyz", frames, 4, name);
      if (position.empty() || orientation.empty()) continue;
      LoggedInstrument& out = trial.instruments[instrument];
      out.poses.resize(frames);
      for (size_t i = 0; i < frames; ++i) {
        out.poses[i].position = Eigen::Vector3d(position[3 * i], position[3 * i + 1], position[3 * i + 2]);
        Eigen::Quaterniond q(orientation[4 * i], orientation[4 * i + 1], orientation[4 * i + 2],
                             orientation[4 * i + 3]);
        // A logged zero quaternion (a tool never seen) renders at identity rather than as NaN.
        out.poses[i].orientation = q.norm() > 1e-9 ? q.normalized() : Eigen::Quaterniond::Identity();
      }
    }
  }
  trial.gum_force_N = read_rows<double>(file, "probes/gum_force_N", frames, 1, name);
  trial.glottic_opening_frac = read_rows<double>(file, "probes/glottic_opening_frac", frames, 1, name);
  trial.insertion_depth_m = read_rows<double>(file, "probes/insertion_depth_m", frames, 1, name);
  trial.blade_tip_m = as_points(read_rows<double>(file, "probes/blade_tip_position_m", frames, 3, name));
  trial.sightline_hit_m = as_points(read_rows<double>(file, "probes/sightline_hit_m", frames, 3, name));
  for (std::int32_t label : read_rows<std::int32_t>(file, "probes/sightline_label", frames, 1, name))
    trial.sightline_label.push_back(label);
  if (h5::is_dataset(file, "probes/labels")) trial.labels = h5::read_string_list(file, "probes/labels");
  if (h5::is_dataset(file, "events/time_s")) {
    const auto time = h5::read_dataset<double>(file, "events/time_s");
    const auto kind = h5::read_dataset<std::int32_t>(file, "events/kind");
    const auto value = h5::read_dataset<double>(file, "events/value");
    if (kind.size() != time.size() || value.size() != time.size())
      throw Error(fmt::format("{}: events/* have different lengths", name));
    for (size_t i = 0; i < time.size(); ++i) trial.events.push_back({time[i], kind[i], value[i]});
  }
  if (h5::is_group(file, "outcome")) {
    h5::Handle outcome = h5::open_group(file, "outcome");
    if (h5::has_attribute(outcome.get(), "result")) trial.outcome = h5::read_string_attribute(outcome.get(), "result");
    if (h5::has_attribute(outcome.get(), "end_time_s"))
      trial.outcome_time_s = h5::read_double_attribute(outcome.get(), "end_time_s");
  }
  return trial;
}

std::string event_kind_name(int kind) {
  const std::optional<schema::EventKind> known = schema::event_kind_from_code(kind);
  return known ? std::string(schema::name(*known)) : fmt::format("event {}", kind);
}
}  // namespace eti::render
