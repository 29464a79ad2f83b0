#include "adpro/cloud/ply_io.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

namespace adpro {
namespace {

namespace fs = std::filesystem;

class PlyIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("adpro_ply_test_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  static PointCloud Line(int n, float z) {
    PointCloud c;
    for (int i = 0; i < n; ++i) {
      c.points.emplace_back(0.01f * static_cast<float>(i), -0.5f + 0.003f * static_cast<float>(i), z);
    }
    return c;
  }

  fs::path dir_;
};

// What another program sees: PCL's own PLY reader gets every point, in order, with its
// part's colour.
TEST_F(PlyIoTest, PclReadsBackEveryPointWithItsPartsColour) {
  const std::vector<ColoredCloud> parts = {{Line(100, 0.0f), Rgb{160, 160, 160}},
                                           {Line(7, 0.25f), Rgb{30, 90, 230}},
                                           {Line(0, 1.0f), Rgb{255, 0, 0}},  // an empty part adds nothing
                                           {Line(13, -0.125f), Rgb{20, 180, 60}}};
  const std::string path = Path("parts.ply");
  ASSERT_TRUE(WriteColoredPly(path, parts).ok());

  pcl::PointCloud<pcl::PointXYZRGB> read;
  ASSERT_EQ(pcl::io::loadPLYFile(path, read), 0);
  ASSERT_EQ(read.size(), 120u);
  std::size_t k = 0;
  for (const ColoredCloud& part : parts) {
    for (const Eigen::Vector3f& p : part.cloud.points) {
      const pcl::PointXYZRGB& q = read[k++];
      EXPECT_EQ(q.getVector3fMap(), p) << "point " << k - 1;  // binary: exact
      EXPECT_EQ(q.r, part.color.red);
      EXPECT_EQ(q.g, part.color.green);
      EXPECT_EQ(q.b, part.color.blue);
    }
  }
}

TEST_F(PlyIoTest, TheFileIsBinaryPlyWithRedGreenBlueBytes) {
  const std::string path = Path("header.ply");
  ASSERT_TRUE(WriteColoredPly(path, {{Line(3, 0.0f), Rgb{1, 2, 3}}}).ok());
  std::ifstream in(path, std::ios::binary);
  std::string header, line;
  while (std::getline(in, line) && line != "end_header") header += line + "\n";
  EXPECT_EQ(line, "end_header");
  EXPECT_NE(header.find("format binary_little_endian 1.0\n"), std::string::npos) << header;
  EXPECT_NE(header.find("element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                        "property uchar red\nproperty uchar green\nproperty uchar blue\n"),
            std::string::npos)
      << header;
}

TEST_F(PlyIoTest, AnUnwritablePathIsAnErrorNamingIt) {
  const std::string path = Path("no_such_folder/x.ply");
  const Status s = WriteColoredPly(path, {{Line(3, 0.0f), Rgb{}}});
  EXPECT_EQ(s.code(), StatusCode::kInternal);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
}

TEST_F(PlyIoTest, NoPointsOrANonFinitePointIsRefused) {
  const std::string path = Path("bad.ply");
  EXPECT_EQ(WriteColoredPly(path, {}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(WriteColoredPly(path, {{PointCloud{}, Rgb{}}}).code(), StatusCode::kInvalidArgument);
  PointCloud with_nan = Line(5, 0.0f);
  with_nan.points[3].y() = std::numeric_limits<float>::quiet_NaN();
  const Status s = WriteColoredPly(path, {{Line(2, 0.0f), Rgb{}}, {with_nan, Rgb{}}});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("part 1, point 3"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(path));
}

}  // namespace
}  // namespace adpro
