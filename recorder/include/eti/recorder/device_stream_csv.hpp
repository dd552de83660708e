#pragma once
// Device stream files (data-schema/device-stream-v1.md): recorded sensor samples as CSV. The whole file is read
// and checked before a recording starts, so a bad row is an error before any log exists.
#include <filesystem>
#include <memory>
#include <optional>
#include <string_view>

#include "eti/recorder/input_source.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::recorder {

/// Parsed device stream: the declared sensors and every sample in file order.
struct DeviceStream {
  std::vector<SensorInfo> sensors;
  std::vector<SensorSample> samples;  // receive_time_s = device_time_s - origin
  std::optional<double> origin_s;     // the "#origin" line; without it the origin is the first row's device time
};

/// Parses the text; `origin` names the source in messages. Throws eti::Error "ORIGIN:LINE: what" for NaN or
/// infinite values, a device time earlier than the previous row's, an undeclared sensor, a malformed number, a wrong
/// column count or a quaternion that is not unit length.
DeviceStream parse_device_stream(std::string_view text, std::string_view origin);
DeviceStream read_device_stream(const std::filesystem::path& path);

/// Writes a stream in the same format (round-trips exactly: numbers are printed with 17 significant digits).
std::string format_device_stream(const DeviceStream& stream);

/// A log's input samples as a device stream that `eti record --input FILE.csv` reads back to the same trial: every
/// logged sample of every sensor, in receive-time order, with its receive time as the device time and origin 0, so
/// each sample is consumed by the frame that consumed it in the log.
DeviceStream device_stream_of_log(const schema::TrialLogReader& log);

/// An offline source replaying a device stream file.
std::unique_ptr<InputSource> make_file_source(const std::filesystem::path& path);
std::unique_ptr<InputSource> make_stream_source(DeviceStream stream, std::string description);
}  // namespace eti::recorder
