#include "eti/recorder/device_stream_csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "eti/common/error.hpp"

namespace eti::recorder {
namespace {
constexpr std::string_view kMagic = "#eti-device-stream,1";
constexpr std::string_view kSensorDirective = "#sensor,";
constexpr std::string_view kOriginDirective = "#origin,";
constexpr std::string_view kHeader = "device_time_s,sensor,x_m,y_m,z_m,qw,qx,qy,qz";
constexpr double kUnitTolerance = 1e-3;  // |q| may differ from 1 by rounding in the device's text output
const std::vector<std::string_view> kKinds = {"haptic_stylus", "em_tracker", "hand_controller", "synthetic"};

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  for (auto& field : fields) {
    while (!field.empty() && (field.front() == ' ' || field.front() == '\t')) field.remove_prefix(1);
    while (!field.empty() && (field.back() == ' ' || field.back() == '\t')) field.remove_suffix(1);
  }
  return fields;
}

class LineError {
 public:
  LineError(std::string_view origin, size_t line) : origin_(origin), line_(line) {}
  [[noreturn]] void fail(const std::string& what) const { throw Error(fmt::format("{}:{}: {}", origin_, line_, what)); }
  double number(std::string_view field, const char* column) const {
    double value = 0;
    const char* end = field.data() + field.size();
    const auto [ptr, ec] = std::from_chars(field.data(), end, value);
    if (field.empty() || ec != std::errc() || ptr != end) fail(fmt::format("{} '{}' is not a number", column, field));
    if (!std::isfinite(value)) fail(fmt::format("{} is {} (values must be finite)", column, field));
    return value;
  }

 private:
  std::string_view origin_;
  size_t line_;
};

SensorInfo parse_sensor(const std::vector<std::string_view>& fields, const LineError& at) {
  // #sensor,ID,KIND,RATE_HZ[,ACTIVATION...]
  if (fields.size() < 4) at.fail("a sensor declaration is '#sensor,ID,KIND,RATE_HZ[,ACTIVATION_NAME...]'");
  SensorInfo info;
  info.id = std::string(fields[1]);
  if (info.id.empty() || info.id.find_first_of("/ .") != std::string::npos)
    at.fail(fmt::format("sensor id '{}' must be non-empty without '/', '.' or spaces", info.id));
  info.kind = std::string(fields[2]);
  if (std::find(kKinds.begin(), kKinds.end(), info.kind) == kKinds.end())
    at.fail(fmt::format("sensor kind '{}' is not haptic_stylus, em_tracker, hand_controller or synthetic", info.kind));
  info.rate_hz = at.number(fields[3], "rate_hz");
  if (info.rate_hz <= 0) at.fail("rate_hz must be > 0");
  for (size_t i = 4; i < fields.size(); ++i) {
    if (fields[i].empty()) at.fail("an activation name is empty");
    info.activation_names.emplace_back(fields[i]);
  }
  return info;
}

// Columns 2..8: position and orientation. A quaternion unit within rounding is kept as written (a file written from
// a log reads back bit for bit); one further off, within the tolerance, is normalised.
void read_pose(const std::vector<std::string_view>& fields, const LineError& at, SensorSample& sample) {
  static constexpr const char* kPositionNames[3] = {"x_m", "y_m", "z_m"};
  static constexpr const char* kQuaternionNames[4] = {"qw", "qx", "qy", "qz"};
  for (int i = 0; i < 3; ++i) sample.position_m[i] = at.number(fields[2 + i], kPositionNames[i]);
  double norm2 = 0;
  for (int i = 0; i < 4; ++i) {
    sample.orientation_wxyz[i] = at.number(fields[5 + i], kQuaternionNames[i]);
    norm2 += sample.orientation_wxyz[i] * sample.orientation_wxyz[i];
  }
  const double norm = std::sqrt(norm2);
  if (std::abs(norm - 1.0) > kUnitTolerance) at.fail(fmt::format("quaternion has length {:.6g}, not 1", norm));
  if (std::abs(norm - 1.0) > 4 * std::numeric_limits<double>::epsilon())
    for (double& q : sample.orientation_wxyz) q /= norm;
}

// "#origin,T": the device time that counts as receive time 0 (without it, the first row's).
double parse_origin(const std::vector<std::string_view>& fields, const LineError& at) {
  if (fields.size() != 2) at.fail("the origin line is '#origin,DEVICE_TIME_S'");
  return at.number(fields[1], "origin");
}
}  // namespace

DeviceStream parse_device_stream(std::string_view text, std::string_view origin) {
  DeviceStream stream;
  std::map<std::string, size_t, std::less<>> sensor_index;
  bool header_seen = false;
  double previous_time = -INFINITY;
  size_t line_number = 0;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const LineError at(origin, line_number);
    if (line_number == 1) {
      if (line != kMagic) at.fail(fmt::format("not a device stream: the first line must be '{}'", kMagic));
      continue;
    }
    if (line.empty()) continue;
    if (line.starts_with(kSensorDirective)) {
      if (header_seen) at.fail("sensor declarations must come before the column header");
      SensorInfo info = parse_sensor(split(line), at);
      if (sensor_index.contains(info.id)) at.fail(fmt::format("sensor '{}' is declared twice", info.id));
      sensor_index.emplace(info.id, stream.sensors.size());
      stream.sensors.push_back(std::move(info));
      continue;
    }
    if (line.starts_with(kOriginDirective)) {
      if (header_seen) at.fail("the origin line must come before the column header");
      stream.origin_s = parse_origin(split(line), at);
      continue;
    }
    if (line.front() == '#') continue;
    if (!header_seen) {
      if (!line.starts_with(kHeader) || (line.size() > kHeader.size() && line.substr(kHeader.size()) != ",activation"))
        at.fail(fmt::format("the column header must be '{}[,activation]'", kHeader));
      if (stream.sensors.empty()) at.fail("no sensor is declared ('#sensor,ID,KIND,RATE_HZ' lines)");
      header_seen = true;
      continue;
    }
    const std::vector<std::string_view> fields = split(line);
    if (fields.size() < 2) at.fail("a sample row needs device_time_s,sensor,x,y,z,qw,qx,qy,qz");
    const auto found = sensor_index.find(fields[1]);
    if (found == sensor_index.end())
      at.fail(fmt::format("unknown sensor '{}' (not declared by a #sensor line)", fields[1]));
    const SensorInfo& sensor = stream.sensors[found->second];
    const size_t expected = 9 + sensor.activation_names.size();
    if (fields.size() != expected)
      at.fail(fmt::format("sensor '{}' rows have {} columns ({} activations), this one has {}", sensor.id, expected,
                          sensor.activation_names.size(), fields.size()));
    SensorSample sample;
    sample.sensor = found->second;
    sample.device_time_s = at.number(fields[0], "device_time_s");
    if (sample.device_time_s < previous_time)
      at.fail(fmt::format("device_time_s {} is earlier than the previous row's {} (time must not go back)", fields[0],
                          previous_time));
    previous_time = sample.device_time_s;
    read_pose(fields, at, sample);
    for (size_t i = 0; i < sensor.activation_names.size(); ++i)
      sample.activation.push_back(at.number(fields[9 + i], sensor.activation_names[i].c_str()));
    stream.samples.push_back(std::move(sample));
  }
  if (line_number == 0) throw Error(fmt::format("{}: empty file, not a device stream", origin));
  if (!header_seen) throw Error(fmt::format("{}: no column header line '{}'", origin, kHeader));
  if (stream.samples.empty()) throw Error(fmt::format("{}: no samples", origin));
  const double first = stream.origin_s.value_or(stream.samples.front().device_time_s);
  for (SensorSample& sample : stream.samples) sample.receive_time_s = sample.device_time_s - first;
  return stream;
}

DeviceStream read_device_stream(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("cannot read device stream {}", path.string()));
  std::ostringstream text;
  text << in.rdbuf();
  return parse_device_stream(text.str(), path.string());
}

std::string format_device_stream(const DeviceStream& stream) {
  std::string text = std::string(kMagic) + "\n";
  for (const SensorInfo& sensor : stream.sensors) {
    text += fmt::format("#sensor,{},{},{:.17g}", sensor.id, sensor.kind, sensor.rate_hz);
    for (const std::string& name : sensor.activation_names) text += "," + name;
    text += "\n";
  }
  if (stream.origin_s) text += fmt::format("{}{:.17g}\n", kOriginDirective, *stream.origin_s);
  text += std::string(kHeader) + ",activation\n";
  for (const SensorSample& s : stream.samples) {
    text += fmt::format("{:.17g},{}", s.device_time_s, stream.sensors.at(s.sensor).id);
    for (double v : s.position_m) text += fmt::format(",{:.17g}", v);
    for (double v : s.orientation_wxyz) text += fmt::format(",{:.17g}", v);
    for (double v : s.activation) text += fmt::format(",{:.17g}", v);
    text += "\n";
  }
  return text;
}

namespace {
class StreamSource final : public InputSource {
 public:
  StreamSource(DeviceStream stream, std::string description)
      : stream_(std::move(stream)), description_(std::move(description)) {}
  const std::vector<SensorInfo>& sensors() const override { return stream_.sensors; }
  std::string description() const override { return description_; }
  bool poll(double until_s, std::vector<SensorSample>& out) override {
    while (next_ < stream_.samples.size() && stream_.samples[next_].receive_time_s <= until_s)
      out.push_back(stream_.samples[next_++]);
    return next_ < stream_.samples.size();
  }

 private:
  DeviceStream stream_;
  std::string description_;
  size_t next_ = 0;
};
}  // namespace

std::unique_ptr<InputSource> make_stream_source(DeviceStream stream, std::string description) {
  return std::make_unique<StreamSource>(std::move(stream), std::move(description));
}

std::unique_ptr<InputSource> make_file_source(const std::filesystem::path& path) {
  return make_stream_source(read_device_stream(path), "file:" + path.string());
}
namespace {
// The samples of one logged sensor, each with its receive time as its device time.
void add_logged_samples(const schema::SensorRows& rows, std::size_t sensor, std::vector<SensorSample>& out) {
  for (std::size_t r = 0; r < rows.receive_time_s.size(); ++r) {
    SensorSample sample;
    sample.sensor = sensor;
    sample.device_time_s = rows.receive_time_s[r];
    sample.receive_time_s = rows.receive_time_s[r];
    for (std::size_t i = 0; i < 3; ++i) sample.position_m[i] = rows.position_m.values[3 * r + i];
    for (std::size_t i = 0; i < 4; ++i) sample.orientation_wxyz[i] = rows.orientation_wxyz.values[4 * r + i];
    const auto width = static_cast<std::size_t>(rows.activation.width);
    for (std::size_t i = 0; i < rows.activation_names.size(); ++i)
      sample.activation.push_back(rows.activation.values[width * r + i]);
    out.push_back(std::move(sample));
  }
}
}  // namespace

DeviceStream device_stream_of_log(const schema::TrialLogReader& log) {
  DeviceStream stream;
  stream.origin_s = 0.0;
  for (const std::string& id : log.sensor_ids()) {
    const schema::SensorRows rows = log.sensor(id);
    stream.sensors.push_back({rows.id, rows.kind, rows.rate_hz, rows.activation_names});
    add_logged_samples(rows, stream.sensors.size() - 1, stream.samples);
  }
  std::stable_sort(stream.samples.begin(), stream.samples.end(),
                   [](const SensorSample& a, const SensorSample& b) { return a.receive_time_s < b.receive_time_s; });
  if (stream.samples.empty()) throw Error(fmt::format("{}: the log holds no input samples", log.path().string()));
  return stream;
}
}  // namespace eti::recorder
