// ReadPcd on the inputs fuzz_pcd found (docs/reliability.md, "Fuzzing"), kept in
// tests/data/fuzz/: a header whose COUNT makes PCL reserve 171 GB before it reads the body
// (now refused from the header, before PCL sees it); a file with no points (PCL's conversion
// took the address of point 0 of an empty vector: undefined behaviour that UBSan reports; now
// an empty cloud); x y z of SIZE 4 1 3 (PCL's conversion copied 4 bytes of z from past the
// end of the body: a heap overflow under ASan; now refused); and a header with FIELDS three
// times, the input on which ASan found its heap corrupted inside PCL's readHeader (PCL is not
// instrumented; the write happened on an earlier input): headers out of PCD v0.7's layout are
// now refused before PCL reads them; and a header with a line PCL does not know before DATA
// and a COUNT of 127 digits, on which PCL went on to reserve 64 GB for the ASCII body; and
// header lines after DATA, which PCL's parser reads on into (a second FIELDS there left the
// cloud's buffer pointing at memory that was never allocated: a bad free).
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
}

TEST(PcdFuzzRegression, BodyLargerThanTheFileIsRefusedFromTheHeader) {
  const std::string path = TempPath("large.pcd");
  WriteText(path,
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 100000000\nWIDTH 40\n"
            "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 40\nDATA binary\n0123456789");
  auto result = ReadPcd(path);
  std::remove(path.c_str());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("bytes can hold"), std::string::npos) << result.status().message();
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
}

TEST(PcdFuzzRegression, HeadersOutOfLayoutAreRefusedBeforePcl) {
  auto repeated = ReadPcd(Data("pcd_repeated_fields.pcd"));
  ASSERT_FALSE(repeated.ok());
  EXPECT_EQ(repeated.status().code(), StatusCode::kInvalidArgument);

  auto after_data = ReadPcd(Data("pcd_header_after_data.pcd"));
  ASSERT_FALSE(after_data.ok());
  EXPECT_EQ(after_data.status().code(), StatusCode::kInvalidArgument);

  auto unknown = ReadPcd(Data("pcd_unknown_line.pcd"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.status().code(), StatusCode::kInvalidArgument);

  const std::string body = "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n";
  const char* const headers[] = {
      "VERSION 0.7\nSIZE 4 4 4\nFIELDS x y z\nTYPE F F F\nCOUNT 1 1 1\n",             // SIZE before FIELDS
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\n",               // too few sizes
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNTS 1 1 1 1\n",          // PCL's prefix match
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nCOUNT 1 1 1\n",             // size 3
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nCOUNT 1 1 1\n",             // type Q
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 -1\n",            // negative count
      "VERSION 0.7\nFIELDS x y z\nFIELDS x y z w\nSIZE 4 4 4 4\nTYPE F F F F\n",      // FIELDS twice
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOLOR 1 1 1\n",             // not a keyword
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDATA ascii\nCOUNT 1 1 1\n",  // after DATA
  };
  for (const char* header : headers) {
    const std::string path = TempPath("layout.pcd");
    WriteText(path, header + body);
    auto result = ReadPcd(path);
    std::remove(path.c_str());
    ASSERT_FALSE(result.ok()) << header;
    EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument) << header;
  }
  // The same body with a header in order reads.
  const std::string path = TempPath("layout_ok.pcd");
  WriteText(path, std::string("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n") + body);
  auto ok = ReadPcd(path);
  std::remove(path.c_str());
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  ASSERT_EQ(ok->cloud.size(), 1u);
  EXPECT_FLOAT_EQ(ok->cloud.points[0].z(), 3.0f);
}

TEST(PcdFuzzRegression, DoubleCoordinatesAreRefusedNotZeroed) {
  // PCL's conversion maps only FLOAT32 x y z; it left these at 0.
  const std::string path = TempPath("double.pcd");
  WriteText(path,
            "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n");
  auto result = ReadPcd(path);
  std::remove(path.c_str());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("is not one 4-byte float"), std::string::npos)
      << result.status().message();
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
