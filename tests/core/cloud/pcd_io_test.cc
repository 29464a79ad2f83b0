#include "adpro/cloud/pcd_io.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace adpro {
namespace {

namespace fs = std::filesystem;

class PcdIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("adpro_pcd_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  static PointCloud Sample() {
    PointCloud c;
    for (int i = 0; i < 500; ++i) {
      c.points.emplace_back(0.001f * static_cast<float>(i), std::sin(0.1f * static_cast<float>(i)),
                            -0.25f + 1e-4f * static_cast<float>(i * i));
    }
    return c;
  }

  static void WriteText(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
  }

  fs::path dir_;
};

TEST_F(PcdIoTest, RoundTripInEveryEncoding) {
  const PointCloud original = Sample();
  for (PcdEncoding encoding : {PcdEncoding::kAscii, PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    const std::string path = Path("round_trip.pcd");
    ASSERT_TRUE(WritePcd(path, original, encoding).ok());
    const auto read = ReadPcd(path);
    ASSERT_TRUE(read.ok()) << read.status().ToString();
    ASSERT_EQ(read->cloud.size(), original.size());
    for (std::size_t i = 0; i < original.size(); ++i) {
      // Binary encodings are exact; ascii keeps 9 significant digits (float round-trip).
      EXPECT_EQ(read->cloud.points[i], original.points[i]) << "point " << i;
    }
  }
}

TEST_F(PcdIoTest, ReadsTheRealScans) {
  const auto bun0 = ReadPcd(std::string(ADPRO_TEST_DATA_DIR) + "/bun0.pcd");
  ASSERT_TRUE(bun0.ok()) << bun0.status().ToString();
  EXPECT_EQ(bun0->cloud.size(), 397u);
  const auto milk = ReadPcd(std::string(ADPRO_TEST_DATA_DIR) + "/milk.pcd");  // binary_compressed
  ASSERT_TRUE(milk.ok()) << milk.status().ToString();
  EXPECT_EQ(milk->cloud.size(), 13704u);
}

TEST_F(PcdIoTest, MissingFileIsNotFound) {
  const auto r = ReadPcd(Path("does_not_exist.pcd"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
}

TEST_F(PcdIoTest, TruncatedBinaryFileIsAnError) {
  const std::string full = Path("full.pcd");
  ASSERT_TRUE(WritePcd(full, Sample(), PcdEncoding::kBinary).ok());
  std::ifstream in(full, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string cut = Path("cut.pcd");
  WriteText(cut, bytes.substr(0, bytes.size() / 2));
  const auto r = ReadPcd(cut);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("cut.pcd"), std::string::npos) << r.status().message();
}

TEST_F(PcdIoTest, TruncatedCompressedFileIsAnError) {
  const std::string full = Path("full.pcd");
  ASSERT_TRUE(WritePcd(full, Sample(), PcdEncoding::kBinaryCompressed).ok());
  std::ifstream in(full, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string cut = Path("cut.pcd");
  WriteText(cut, bytes.substr(0, bytes.size() - 200));
  EXPECT_FALSE(ReadPcd(cut).ok());
}

TEST_F(PcdIoTest, TruncatedAsciiFileIsAnError) {
  const std::string path = Path("short.pcd");
  WriteText(path,
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n0 0 0\n1 1 1\n");
  const auto r = ReadPcd(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
}

TEST_F(PcdIoTest, MalformedHeaderIsAnError) {
  const std::string path = Path("garbage.pcd");
  WriteText(path, "this is not a point cloud\n\x01\x02\x03 at all\n");
  const auto r = ReadPcd(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);

  const std::string empty = Path("empty.pcd");
  WriteText(empty, "");
  EXPECT_FALSE(ReadPcd(empty).ok());
}

TEST_F(PcdIoTest, MissingXyzFieldIsAnError) {
  const std::string path = Path("no_z.pcd");
  WriteText(path,
            "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 2\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n0 0\n1 1\n");
  const auto r = ReadPcd(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("'z'"), std::string::npos) << r.status().message();
}

TEST_F(PcdIoTest, NonFinitePointsAreRejectedOrDroppedOnRequest) {
  PointCloud c = Sample();
  c.points[17].y() = std::numeric_limits<float>::quiet_NaN();
  c.points[40].z() = std::numeric_limits<float>::infinity();
  const std::string path = Path("nan.pcd");
  ASSERT_TRUE(WritePcd(path, c, PcdEncoding::kBinary).ok());

  const auto rejected = ReadPcd(path);
  ASSERT_FALSE(rejected.ok());
  EXPECT_NE(rejected.status().message().find("point 17"), std::string::npos) << rejected.status().message();

  PcdReadOptions drop;
  drop.non_finite = NonFinitePolicy::kDrop;
  const auto dropped = ReadPcd(path, drop);
  ASSERT_TRUE(dropped.ok()) << dropped.status().ToString();
  EXPECT_EQ(dropped->dropped_non_finite, 2u);
  EXPECT_EQ(dropped->cloud.size(), c.size() - 2);
}

TEST_F(PcdIoTest, HugeDeclaredPointCountIsAnErrorNotACrash) {
#if defined(__SANITIZE_ADDRESS__)
  // PCL's readHeader sizes the body from the header (~120 GB here); a normal build gets
  // std::bad_alloc, which ReadPcd turns into an error, but ASan reports the failed
  // allocation and aborts instead of throwing.
  GTEST_SKIP() << "AddressSanitizer aborts on the 120 GB allocation instead of throwing";
#endif
  const std::string path = Path("huge.pcd");
  WriteText(path,
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100000\n"
            "HEIGHT 100000\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 10000000000\nDATA binary\n");
  const auto r = ReadPcd(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
}

TEST_F(PcdIoTest, PointCountBeyondTheLimitIsRefused) {
  const std::string path = Path("many.pcd");
  ASSERT_TRUE(WritePcd(path, Sample(), PcdEncoding::kBinary).ok());
  PcdReadOptions options;
  options.max_points = 100;
  const auto r = ReadPcd(path, options);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("500 points, beyond the limit of 100"), std::string::npos)
      << r.status().message();
}

}  // namespace
}  // namespace adpro
