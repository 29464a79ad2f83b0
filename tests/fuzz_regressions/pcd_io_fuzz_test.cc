// ReadPcd on the inputs fuzz_pcd found (docs/reliability.md, "Fuzzing"), kept in
// tests/data/fuzz/: a header whose COUNT makes PCL reserve 171 GB before it reads the body
// (now refused from the header, before PCL sees it); a file with no points (PCL's conversion
// took the address of point 0 of an empty vector: undefined behaviour that UBSan reports; now
// an empty cloud); x y z of SIZE 4 1 3 (PCL's conversion copied 4 bytes of z from past the
// end of the body: a heap overflow under ASan; now refused).
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "adpro/cloud/pcd_io.h"

namespace adpro {
namespace {

std::string Data(const std::string& name) { return std::string(ADPRO_TEST_DATA_DIR) + "/fuzz/" + name; }

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/pcd_fuzz_" + std::to_string(::getpid()) + "_" + name;
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST(PcdFuzzRegression, HugeCountIsRefusedFromTheHeader) {
  auto result = ReadPcd(Data("pcd_huge_count.pcd"));
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(result.status().message().find("more than a file of 325 bytes can hold"), std::string::npos)
      << result.status().message();
}

TEST(PcdFuzzRegression, HugeWidthAndHeightAreRefusedFromTheHeader) {
  const std::string path = TempPath("huge.pcd");
  WriteText(path,
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4000000000\n"
            "HEIGHT 4000000000\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4000000000\nDATA binary_compressed\n\x01\x02");
  auto result = ReadPcd(path);
  std::remove(path.c_str());
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
}

TEST(PcdFuzzRegression, XyzFieldsShorterThanAFloatAreRefused) {
  auto result = ReadPcd(Data("pcd_short_fields.pcd"));
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(result.status().message().find("is not one 4-byte float"), std::string::npos)
      << result.status().message();
}

TEST(PcdFuzzRegression, DoubleCoordinatesAreRefusedNotZeroed) {
  const std::string path = TempPath("double.pcd");
  WriteText(path,
            "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n");
  auto result = ReadPcd(path);
  std::remove(path.c_str());
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
}

TEST(PcdFuzzRegression, FileWithNoPointsIsAnEmptyCloudOrRefused) {
  auto result = ReadPcd(Data("pcd_no_points.pcd"));
  if (result.ok()) {
    EXPECT_TRUE(result->cloud.empty());
  } else {
    EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
  }
}

TEST(PcdFuzzRegression, EmptyCloudRoundTrips) {
  const std::string path = TempPath("empty.pcd");
  ASSERT_TRUE(WritePcd(path, PointCloud{}).ok());
  auto result = ReadPcd(path);
  std::remove(path.c_str());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_TRUE(result->cloud.empty());
}

// The header's body-size bound leaves real files alone, the best-compressed included.
TEST(PcdFuzzRegression, HighlyCompressedCloudStillReads) {
  PointCloud zeros;
  zeros.points.assign(100000, Eigen::Vector3f::Zero());
  const std::string path = TempPath("zeros.pcd");
  ASSERT_TRUE(WritePcd(path, zeros, PcdEncoding::kBinaryCompressed).ok());
  auto result = ReadPcd(path);
  std::remove(path.c_str());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->cloud.size(), zeros.size());
}

}  // namespace
}  // namespace adpro
