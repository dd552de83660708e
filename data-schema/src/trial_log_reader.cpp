#include "eti/schema/trial_log_reader.hpp"

#include <algorithm>

#include "eti/schema/trial_log.hpp"
#include "trial_log_file.hpp"
#include "trial_log_h5.hpp"

namespace eti::schema {
namespace fs = std::filesystem;
using log_file::named;
using log_file::read_column;
using log_file::read_rows;

std::string_view name(Control control) {
  switch (control) {
    case Control::head_angle_rad:
      return "head_angle_rad";
    case Control::jaw_angle_rad:
      return "jaw_angle_rad";
    case Control::table_angle_rad:
      return "table_angle_rad";
  }
  return {};
}

TrialLogReader::TrialLogReader(const fs::path& path) : file_(std::make_unique<File>()) {
  file_->path = path;
  file_->handle = named(path, [&] { return open_trial_log(path); });
}
TrialLogReader::TrialLogReader(TrialLogReader&&) noexcept = default;
TrialLogReader& TrialLogReader::operator=(TrialLogReader&&) noexcept = default;
TrialLogReader::~TrialLogReader() = default;

const fs::path& TrialLogReader::path() const { return file_->path; }

bool TrialLogReader::complete() const {
  return named(path(), [&] { return h5::is_group(file_->root(), "outcome"); });
}

namespace {
// A /meta attribute through `read`, nullopt when /meta or the attribute is absent.
template <class F>
auto meta_attribute(hid_t root, std::string_view name, F read) -> std::optional<decltype(read(hid_t{}))> {
  if (!h5::is_group(root, "meta")) return std::nullopt;
  h5::Handle meta = h5::open_group(root, "meta");
  if (!h5::has_attribute(meta.get(), name)) return std::nullopt;
  return read(meta.get());
}

std::string text_dtype_check(hid_t object, std::string_view name) {
  const std::string dtype = h5::attribute_dtype(object, name);
  if (dtype != "string") throw Error(fmt::format("meta/{} is {}, not text", name, dtype));
  return h5::read_string_attribute(object, name);
}
}  // namespace

std::optional<std::string> TrialLogReader::meta_text(std::string_view name) const {
  return named(path(), [&] {
    return meta_attribute(file_->root(), name, [&](hid_t meta) { return text_dtype_check(meta, name); });
  });
}

std::optional<double> TrialLogReader::meta_number(std::string_view name) const {
  return named(path(), [&] {
    return meta_attribute(file_->root(), name, [&](hid_t meta) { return h5::read_double_attribute(meta, name); });
  });
}

std::optional<std::int64_t> TrialLogReader::meta_integer(std::string_view name) const {
  return named(path(), [&] {
    return meta_attribute(file_->root(), name, [&](hid_t meta) { return h5::read_int_attribute(meta, name); });
  });
}

std::string TrialLogReader::required_meta_text(std::string_view name) const {
  std::optional<std::string> value = meta_text(name);
  if (!value) throw Error(fmt::format("{}: meta has no attribute '{}'", path().string(), name));
  return *value;
}

double TrialLogReader::required_meta_number(std::string_view name) const {
  std::optional<double> value = meta_number(name);
  if (!value) throw Error(fmt::format("{}: meta has no attribute '{}'", path().string(), name));
  return *value;
}

std::string TrialLogReader::scene_text() const {
  return named(path(), [&] {
    if (!h5::is_dataset(file_->root(), "scene/text")) throw Error("no dataset scene/text");
    return h5::read_string_dataset(file_->root(), "scene/text");
  });
}

std::uint64_t TrialLogReader::frame_rows() const {
  return named(path(), [&] {
    if (!h5::is_dataset(file_->root(), "frames/tick")) throw Error("no dataset frames/tick");
    const std::vector<hsize_t> shape = h5::dataset_shape(file_->root(), "frames/tick");
    if (shape.size() != 1) throw Error(fmt::format("frames/tick has {} dimensions, not 1", shape.size()));
    return static_cast<std::uint64_t>(shape[0]);
  });
}

std::vector<std::int64_t> TrialLogReader::frame_ticks() const {
  return named(path(), [&] { return read_column<std::int64_t>(file_->root(), "frames/tick"); });
}

std::vector<double> TrialLogReader::frame_times_s() const {
  return named(path(), [&] { return read_column<double>(file_->root(), "frames/time_s"); });
}

std::vector<std::uint64_t> TrialLogReader::frame_state_hashes() const {
  return named(path(), [&] { return read_column<std::uint64_t>(file_->root(), "frames/state_hash"); });
}

std::optional<std::vector<double>> TrialLogReader::control(Control control) const {
  return named(path(), [&]() -> std::optional<std::vector<double>> {
    const std::string dataset = fmt::format("frames/controls/{}", name(control));
    if (!h5::exists(file_->root(), dataset)) return std::nullopt;
    return read_column<double>(file_->root(), dataset);
  });
}

template <class T>
std::optional<Rows<T>> TrialLogReader::probe(Probe probe) const {
  const ProbeInfo& entry = info(probe);
  return named(path(), [&] {
    return log_file::read_optional_rows<T>(file_->root(), fmt::format("probes/{}", entry.name),
                                           entry.width == 1 ? 1 : 2, entry.width);
  });
}
template std::optional<Rows<double>> TrialLogReader::probe<double>(Probe) const;
template std::optional<Rows<std::int32_t>> TrialLogReader::probe<std::int32_t>(Probe) const;
template std::optional<Rows<std::uint8_t>> TrialLogReader::probe<std::uint8_t>(Probe) const;

std::vector<std::string> TrialLogReader::probe_labels() const {
  return named(path(), [&] {
    if (!h5::exists(file_->root(), "probes/labels")) return std::vector<std::string>{};
    return h5::read_string_list(file_->root(), "probes/labels");
  });
}

namespace {
// The event at row i, whose kind the schema must declare. Its time is as stored: replay verification reports an
// edited time as a difference, feature extraction refuses times out of order.
LoggedEvent checked_event(std::size_t i, double time_s, std::int64_t tick, std::int32_t kind, double value) {
  const std::optional<EventKind> known = event_kind_from_code(kind);
  if (!known) throw Error(fmt::format("events/kind {} at event {} is no event kind of the schema", kind, i));
  return {time_s, tick, *known, value};
}

std::vector<LoggedEvent> read_events(hid_t root, bool complete) {
  const auto time = read_column<double>(root, "events/time_s");
  const auto kind = read_column<std::int32_t>(root, "events/kind");
  const bool has_tick = h5::exists(root, "events/tick"), has_value = h5::exists(root, "events/value");
  const auto tick = has_tick ? read_column<std::int64_t>(root, "events/tick") : std::vector<std::int64_t>();
  const auto value = has_value ? read_column<double>(root, "events/value") : std::vector<double>();
  std::size_t count = std::min(time.size(), kind.size());
  if (has_tick) count = std::min(count, tick.size());
  if (has_value) count = std::min(count, value.size());
  const bool same_lengths = time.size() == count && kind.size() == count && (!has_tick || tick.size() == count) &&
                            (!has_value || value.size() == count);
  if (complete && !same_lengths) throw Error("events/time_s, tick, kind and value differ in length");
  std::vector<LoggedEvent> events;
  events.reserve(count);
  for (std::size_t i = 0; i < count; ++i)
    events.push_back(checked_event(i, time[i], has_tick ? tick[i] : -1, kind[i], has_value ? value[i] : 0.0));
  return events;
}
}  // namespace

std::vector<LoggedEvent> TrialLogReader::events() const {
  return named(path(), [&] { return read_events(file_->root(), h5::is_group(file_->root(), "outcome")); });
}

std::optional<LoggedOutcome> TrialLogReader::outcome() const {
  return named(path(), [&]() -> std::optional<LoggedOutcome> {
    if (!h5::is_group(file_->root(), "outcome")) return std::nullopt;
    h5::Handle group = h5::open_group(file_->root(), "outcome");
    LoggedOutcome outcome;
    for (const char* required : {"result", "end_time_s"})
      if (!h5::has_attribute(group.get(), required))
        throw Error(fmt::format("outcome has no attribute '{}'", required));
    const std::string result = h5::read_string_attribute(group.get(), "result");
    const std::optional<Outcome> known = outcome_from_name(result);
    if (!known) throw Error(fmt::format("outcome/result '{}' is not none, trachea, esophagus or aborted", result));
    outcome.result = *known;
    outcome.end_time_s = h5::read_double_attribute(group.get(), "end_time_s");
    if (h5::has_attribute(group.get(), "placement_time_s"))
      outcome.placement_time_s = h5::read_double_attribute(group.get(), "placement_time_s");
    outcome.recovered =
        h5::has_attribute(group.get(), "recovered") && h5::read_int_attribute(group.get(), "recovered") != 0;
    return outcome;
  });
}
}  // namespace eti::schema
