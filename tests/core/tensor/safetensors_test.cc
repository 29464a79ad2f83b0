#include "adpro/tensor/safetensors.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace adpro {
namespace {

std::vector<unsigned char> WithHeader(const std::string& json, std::size_t data_bytes) {
  std::vector<unsigned char> bytes(8 + json.size() + data_bytes, 0);
  std::uint64_t n = json.size();
  for (int i = 0; i < 8; ++i) bytes[static_cast<std::size_t>(i)] = static_cast<unsigned char>((n >> (8 * i)) & 0xff);
  std::copy(json.begin(), json.end(), bytes.begin() + 8);
  return bytes;
}

std::string ErrorOf(const std::string& json, std::size_t data_bytes) {
  auto file = SafetensorsFile::Parse(WithHeader(json, data_bytes), "test.safetensors");
  EXPECT_FALSE(file.ok()) << json;
  return file.ok() ? "" : file.status().message();
}

class SafetensorsFileTest : public ::testing::Test {
 protected:
  void TearDown() override { std::filesystem::remove_all(Dir()); }
  static std::filesystem::path Dir() {
    return std::filesystem::temp_directory_path() / ("adpro_safetensors_" + std::to_string(::getpid()));
  }
  std::string Path(const std::string& name) {
    std::filesystem::create_directories(Dir());
    return (Dir() / name).string();
  }
};

TEST_F(SafetensorsFileTest, RoundTripsFloatsIntegersAndMetadata) {
  const std::string path = Path("round_trip.safetensors");
  ASSERT_TRUE(WriteSafetensors(path,
                               {FloatTensor("a", {2, 3}, {1, 2, 3, 4, 5, 6.5f}),
                                Int64Tensor("b", {3}, {-1, 0, 1LL << 40})},
                               {{"split", "train"}})
                  .ok());
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  auto file = SafetensorsFile::Read(path);
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  EXPECT_EQ(file->metadata().at("split"), "train");
  EXPECT_EQ(file->tensors().at("a").shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(*file->Floats("a"), (std::vector<float>{1, 2, 3, 4, 5, 6.5f}));
  EXPECT_EQ(*file->Integers("b"), (std::vector<std::int64_t>{-1, 0, 1LL << 40}));
  EXPECT_EQ(file->Floats("b").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(file->Floats("missing").status().code(), StatusCode::kNotFound);
}

TEST_F(SafetensorsFileTest, MissingFileIsNotFound) {
  EXPECT_EQ(SafetensorsFile::Read(Path("nope.safetensors")).status().code(), StatusCode::kNotFound);
}

TEST_F(SafetensorsFileTest, RefusesTruncatedFiles) {
  const std::string path = Path("truncated.safetensors");
  ASSERT_TRUE(WriteSafetensors(path, {FloatTensor("w", {64}, std::vector<float>(64, 1.0f))}).ok());
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 10);
  auto file = SafetensorsFile::Read(path);
  ASSERT_FALSE(file.ok());
  EXPECT_NE(file.status().message().find("'w'"), std::string::npos) << file.status().message();
  EXPECT_NE(file.status().message().find("truncated"), std::string::npos) << file.status().message();

  std::filesystem::resize_file(path, 5);
  EXPECT_NE(SafetensorsFile::Read(path).status().message().find("truncated"), std::string::npos);
}

TEST_F(SafetensorsFileTest, RefusesBadHeaders) {
  EXPECT_NE(ErrorOf("{not json", 0).find("bad header JSON"), std::string::npos);
  EXPECT_NE(ErrorOf("[1, 2]", 0).find("not a JSON object"), std::string::npos);
  // Header length beyond the file.
  auto bytes = WithHeader("{}", 0);
  bytes[0] = 0xff;
  bytes[1] = 0xff;
  auto file = SafetensorsFile::Parse(bytes, "x");
  ASSERT_FALSE(file.ok());
  EXPECT_NE(file.status().message().find("header length"), std::string::npos);
}

TEST_F(SafetensorsFileTest, RefusesBadTensorEntriesNamingTheTensor) {
  EXPECT_NE(ErrorOf(R"({"w": {"dtype": "F16", "shape": [1], "data_offsets": [0, 2]}})", 2).find("tensor 'w': unsupported dtype"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"w": {"dtype": "F32", "shape": [-1], "data_offsets": [0, 4]}})", 4).find("tensor 'w'"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 4]}})", 4).find("need 8"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"w": {"dtype": "F32", "shape": [1], "data_offsets": [0, 8]}})", 4).find("outside the data"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"w": {"dtype": "F32", "shape": [1]}})", 4).find("needs dtype, shape and data_offsets"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"w": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}})", 8).find("gap"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"w": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}})", 8).find("trailing"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"__metadata__": {"a": 1}})", 0).find("__metadata__.a"), std::string::npos);
}

}  // namespace
}  // namespace adpro
