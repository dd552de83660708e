// Device stream CSV files: a good file parses to the exact values and round-trips; each bad-input case is a one-line
// error naming the line.
#include "eti/recorder/device_stream_csv.hpp"

#include <gtest/gtest.h>

#include "eti/common/error.hpp"

namespace eti {
namespace {
using recorder::parse_device_stream;

const std::string kGood =
    "#eti-device-stream,1\n"
    "#sensor,scope_tracker,em_tracker,120,hinge_rad\n"
    "#sensor,ett_tracker,em_tracker,120\n"
    "device_time_s,sensor,x_m,y_m,z_m,qw,qx,qy,qz,activation\n"
    "10.0,scope_tracker,0.1,0.2,0.3,1,0,0,0,0.25\n"
    "# a comment\n"
    "10.0083,ett_tracker,-0.01,0,1e-3,0.7071067811865476,0,0.7071067811865476,0\n"
    "10.0166,scope_tracker,0.1,0.2,0.31,1,0,0,0,0.5\n";

std::string error_of(const std::string& text) {
  try {
    parse_device_stream(text, "s.csv");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// kGood with one more row appended (line 9).
std::string with_row(const std::string& row) { return kGood + row + "\n"; }

TEST(DeviceStreamCsv, ParsesSensorsAndSamples) {
  const auto stream = parse_device_stream(kGood, "s.csv");
  ASSERT_EQ(stream.sensors.size(), 2u);
  EXPECT_EQ(stream.sensors[0].id, "scope_tracker");
  EXPECT_EQ(stream.sensors[0].kind, "em_tracker");
  EXPECT_EQ(stream.sensors[0].rate_hz, 120.0);
  EXPECT_EQ(stream.sensors[0].activation_names, std::vector<std::string>{"hinge_rad"});
  EXPECT_TRUE(stream.sensors[1].activation_names.empty());
  ASSERT_EQ(stream.samples.size(), 3u);
  EXPECT_EQ(stream.samples[1].sensor, 1u);
  EXPECT_EQ(stream.samples[1].position_m[2], 1e-3);
  EXPECT_EQ(stream.samples[2].activation, std::vector<double>{0.5});
  EXPECT_EQ(stream.samples[0].receive_time_s, 0.0) << "receive time counts from the first sample";
  EXPECT_EQ(stream.samples[2].receive_time_s, 10.0166 - 10.0);
  EXPECT_EQ(stream.samples[2].device_time_s, 10.0166);
}

TEST(DeviceStreamCsv, RoundTripsBitForBit) {
  const auto stream = parse_device_stream(kGood, "s.csv");
  const auto again = parse_device_stream(recorder::format_device_stream(stream), "again.csv");
  ASSERT_EQ(again.samples.size(), stream.samples.size());
  for (size_t i = 0; i < stream.samples.size(); ++i) {
    EXPECT_EQ(again.samples[i].device_time_s, stream.samples[i].device_time_s);
    EXPECT_EQ(again.samples[i].position_m, stream.samples[i].position_m);
    EXPECT_EQ(again.samples[i].orientation_wxyz, stream.samples[i].orientation_wxyz);
    EXPECT_EQ(again.samples[i].activation, stream.samples[i].activation);
  }
}

TEST(DeviceStreamCsv, BadRowsNameTheirLine) {
  EXPECT_EQ(error_of(with_row("10.02,scope_tracker,nan,0,0,1,0,0,0,0")), "s.csv:9: x_m is nan (values must be finite)");
  EXPECT_EQ(error_of(with_row("10.0100,scope_tracker,0,0,0,1,0,0,0,0")),
            "s.csv:9: device_time_s 10.0100 is earlier than the previous row's 10.0166 (time must not go back)");
  EXPECT_EQ(error_of(with_row("10.02,tongue_tracker,0,0,0,1,0,0,0")),
            "s.csv:9: unknown sensor 'tongue_tracker' (not declared by a #sensor line)");
  EXPECT_EQ(error_of(with_row("10.02,scope_tracker,0,0.2x,0,1,0,0,0,0")), "s.csv:9: y_m '0.2x' is not a number");
  EXPECT_EQ(error_of(with_row("10.02,scope_tracker,0,,0,1,0,0,0,0")), "s.csv:9: y_m '' is not a number");
  EXPECT_EQ(error_of(with_row("10.02,scope_tracker,0,0,0,1,0,0,0")),
            "s.csv:9: sensor 'scope_tracker' rows have 10 columns (1 activations), this one has 9");
  EXPECT_EQ(error_of(with_row("10.02,scope_tracker,0,0,0,2,0,0,0,0")), "s.csv:9: quaternion has length 2, not 1");
  EXPECT_EQ(error_of(with_row("10.02,scope_tracker,0,0,0,1,0,0,0,inf")),
            "s.csv:9: hinge_rad is inf (values must be finite)");
  EXPECT_EQ(error_of("device_time_s\n"), "s.csv:1: not a device stream: the first line must be '#eti-device-stream,1'");
  EXPECT_EQ(error_of("#eti-device-stream,1\n#sensor,a,lidar,10\n"),
            "s.csv:2: sensor kind 'lidar' is not haptic_stylus, em_tracker, hand_controller or synthetic");
  EXPECT_EQ(error_of("#eti-device-stream,1\n#sensor,a,em_tracker,10\n"),
            "s.csv: no column header line 'device_time_s,sensor,x_m,y_m,z_m,qw,qx,qy,qz'");
}

TEST(DeviceStreamCsv, FileSourceHandsOutSamplesByReceiveTime) {
  auto source = recorder::make_stream_source(parse_device_stream(kGood, "s.csv"), "file:s.csv");
  std::vector<recorder::SensorSample> out;
  EXPECT_TRUE(source->poll(0.005, out));
  EXPECT_EQ(out.size(), 1u);
  EXPECT_TRUE(source->poll(0.01, out));
  EXPECT_EQ(out.size(), 2u);
  EXPECT_FALSE(source->poll(1.0, out)) << "ended once the last sample is handed out";
  EXPECT_EQ(out.size(), 3u);
  EXPECT_EQ(source->description(), "file:s.csv");
}
}  // namespace
}  // namespace eti
