// OpenIGTLink decoding on a byte buffer: the committed fuzz seed stream (POSITION, TRANSFORM, POSITION of another
// device, STATUS, TRANSFORM, packed by the OpenIGTLink library) decodes to its poses in order, in metres, and a
// header declaring an impossible pose body ends the stream. SENSOR messages (the hand controller) decode to their
// values; one declaring more values than its body holds, or a non-finite value, is skipped.
#include "eti/recorder/igtl_decode.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

namespace eti {
namespace {
std::string read_bytes(const std::string& name) {
  std::ifstream in(std::string(ETI_SOURCE_DIR) + "/fuzz/" + name, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(IgtlDecode, SeedStreamGivesItsPosesInOrder) {
  const std::string bytes = read_bytes("corpus/igtl_messages/stream.bin");
  ASSERT_FALSE(bytes.empty());
  recorder::IgtlBufferSource source(bytes);
  recorder::IgtlPose pose;
  ASSERT_EQ(recorder::read_igtl_message(source, pose), recorder::IgtlRead::pose);
  EXPECT_EQ(pose.device_name, "ScopeToTracker");
  EXPECT_NEAR(pose.device_time_s, 1000.0, 1e-6);
  EXPECT_NEAR(pose.position_m[0], 0.001, 1e-9) << "mm on the wire, m decoded";
  EXPECT_NEAR(pose.position_m[2], 0.003, 1e-9);
  EXPECT_NEAR(pose.orientation_wxyz[0], 1.0, 1e-9);
  ASSERT_EQ(recorder::read_igtl_message(source, pose), recorder::IgtlRead::pose);
  EXPECT_EQ(pose.device_name, "EttToTracker");
  EXPECT_NEAR(pose.position_m[0], 0.010, 1e-9);
  EXPECT_NEAR(pose.position_m[1], -0.005, 1e-9);
  EXPECT_NEAR(std::abs(pose.orientation_wxyz[3]), std::sqrt(0.5), 1e-6) << "90 degrees about z";
  ASSERT_EQ(recorder::read_igtl_message(source, pose), recorder::IgtlRead::pose);
  EXPECT_EQ(pose.device_name, "Other");
  EXPECT_EQ(recorder::read_igtl_message(source, pose), recorder::IgtlRead::other) << "STATUS is skipped";
  ASSERT_EQ(recorder::read_igtl_message(source, pose), recorder::IgtlRead::pose);
  EXPECT_NEAR(pose.device_time_s, 1000.03, 1e-6);
  EXPECT_EQ(recorder::read_igtl_message(source, pose), recorder::IgtlRead::end);
}

std::string sensor_bytes(const std::vector<double>& values, int declared_length = -1) {
  std::string bytes = recorder::pack_igtl_sensor("hand_controller", 12.5, values);
  if (declared_length >= 0) bytes[58] = static_cast<char>(declared_length);  // the body's first byte (header: 58)
  return bytes;
}

TEST(IgtlDecode, SensorMessagesGiveTheirValues) {
  const std::string bytes = sensor_bytes({0.5, -1.0, 0.0, 0.75}) + sensor_bytes({0.1, 0.2}, 200) +
                            sensor_bytes({std::numeric_limits<double>::quiet_NaN()}) + sensor_bytes({-0.25});
  recorder::IgtlBufferSource source(bytes);
  recorder::IgtlPose message;
  ASSERT_EQ(recorder::read_igtl_message(source, message), recorder::IgtlRead::sensor);
  EXPECT_EQ(message.device_name, "hand_controller");
  EXPECT_NEAR(message.device_time_s, 12.5, 1e-6);
  EXPECT_EQ(message.values, (std::vector<double>{0.5, -1.0, 0.0, 0.75})) << "float64 on the wire: exact";
  EXPECT_EQ(recorder::read_igtl_message(source, message), recorder::IgtlRead::other) << "200 values declared, 2 sent";
  EXPECT_EQ(recorder::read_igtl_message(source, message), recorder::IgtlRead::other) << "NaN";
  ASSERT_EQ(recorder::read_igtl_message(source, message), recorder::IgtlRead::sensor);
  EXPECT_EQ(message.values, std::vector<double>{-0.25});
  EXPECT_EQ(recorder::read_igtl_message(source, message), recorder::IgtlRead::end);
}

TEST(IgtlDecode, ImpossibleBodySizeEndsTheStream) {
  // A TRANSFORM header declaring a body of about 2^62 bytes (fuzz/regressions/igtl_messages/).
  const std::string bytes = read_bytes("regressions/igtl_messages/igtl_transform_body_size_huge.bin");
  ASSERT_FALSE(bytes.empty());
  recorder::IgtlBufferSource source(bytes);
  recorder::IgtlPose pose;
  EXPECT_EQ(recorder::read_igtl_message(source, pose), recorder::IgtlRead::end);
}
}  // namespace
}  // namespace eti
