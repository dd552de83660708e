// The HTML report in headless Chromium (Debian's chromium): the DOM has every section and chart images that decoded
// (the report's own load check sets data-images-ok), no console errors, and the screenshot is not blank.
#include <cairo.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include "eti/cohort/cohort.hpp"
#include "eti/cohort/synthetic_cohort.hpp"
#include "eti/common/atomic_file.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace {
namespace fs = std::filesystem;
using eti::test::run_command;
using eti::test::shell_quote;
using ::testing::HasSubstr;

std::string chromium() {
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(candidate)) return candidate;
  return "";
}

TEST(ReportInChromium, RendersTablesAndChartsWithoutConsoleErrors) {
  const std::string browser = chromium();
  if (browser.empty()) GTEST_SKIP() << "chromium not installed";
  eti::test::TempDir dir;
  eti::cohort::SyntheticCohortOptions small;
  small.trainees = 10;
  small.trials_per_trainee = 5;
  eti::cohort::write_synthetic_cohort(dir / "logs", small);
  eti::cohort::CohortOptions o;
  o.inputs = {dir / "logs"};
  o.model = fs::path(ETI_SOURCE_DIR) / "models" / "seed-table-6.2.json";
  o.ratings = {dir / "logs" / "ratings_R1.csv", dir / "logs" / "ratings_R2.csv"};
  o.out = dir / "out";
  eti::cohort::run_cohort(o);
  const std::string url = "file://" + (dir / "out" / "report.html").string();
  const std::string flags = " --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir=" +
                            shell_quote((dir / "profile").string()) + " --enable-logging=stderr --v=0";
  const auto dom =
      run_command("timeout 120 " + browser + flags + " --virtual-time-budget=5000 --dump-dom " + shell_quote(url));
  ASSERT_EQ(dom.exit_status, 0) << dom.stderr_text;
  // Every section of the report.
  for (const char* id : {"<table id=\"overview\">", "<table id=\"all-trials\">", "<table id=\"agreement\">",
                         "<h2>Score distribution</h2>", "<h2>Trainees</h2>", "<h2>Flagged trials</h2>"})
    EXPECT_THAT(dom.stdout_text, HasSubstr(id));
  EXPECT_THAT(dom.stdout_text, HasSubstr("data-images-ok=\"true\""));
  EXPECT_THAT(dom.stdout_text, HasSubstr("<img class=\"chart\""));
  // Console messages are logged as "CONSOLE(" / ":CONSOLE"; the report has none (no errors, no warnings).
  EXPECT_THAT(dom.stderr_text, ::testing::Not(HasSubstr("CONSOLE")));
  EXPECT_THAT(dom.stderr_text, ::testing::Not(HasSubstr("Uncaught")));

  const fs::path shot = dir / "shot.png";
  const auto screenshot = run_command("timeout 120 " + browser + flags + " --window-size=1200,1600 --screenshot=" +
                                      shell_quote(shot.string()) + " " + shell_quote(url));
  ASSERT_EQ(screenshot.exit_status, 0) << screenshot.stderr_text;
  ASSERT_TRUE(fs::exists(shot));
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> image(
      cairo_image_surface_create_from_png(shot.c_str()), &cairo_surface_destroy);
  ASSERT_EQ(cairo_surface_status(image.get()), CAIRO_STATUS_SUCCESS);
  const int width = cairo_image_surface_get_width(image.get()), height = cairo_image_surface_get_height(image.get());
  const int stride = cairo_image_surface_get_stride(image.get());
  const unsigned char* data = cairo_image_surface_get_data(image.get());
  // Pixels that are neither the white background nor grey text: the chart bars (blue) and table header (light blue).
  long coloured = 0, non_white = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const unsigned char* p = data + y * stride + 4 * x;  // BGRA
      const int b = p[0], g = p[1], r = p[2];
      non_white += (r < 250 || g < 250 || b < 250);
      coloured += (b > r + 40);
    }
  EXPECT_GT(non_white, width * height / 100);
  EXPECT_GT(coloured, 500);  // the bars of the score distribution
}
}  // namespace
