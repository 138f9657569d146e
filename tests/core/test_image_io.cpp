#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <fstream>

#include "../common/test_util.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/image_io.hpp"

namespace biscale {
namespace {

namespace fs = std::filesystem;

std::string bytes_of(const fs::path& path) { return read_text_file(path); }

fs::path write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

ImageF ramp(int w, int h, int channels) {
  ImageF image(w, h, channels);
  for (std::size_t k = 0; k < image.data.size(); ++k) image.data[k] = float(k % 97) / 97.0f;
  return image;
}

TEST(ImageIo, ExrRoundTripIsBitExact) {
  test::TempDir dir;
  const ImageF image = ramp(7, 5, 3);
  write_exr(dir / "a.exr", image, {"R", "G", "B"}, {{"note", "hello"}});
  ExrAttributes attributes;
  const ImageF back = read_exr_float(dir / "a.exr", {"R", "G", "B"}, &attributes);
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.data, image.data);
  EXPECT_EQ(attributes["note"], "hello");
}

// Damaged headers (issue 18) are refused before anything is allocated, at
// once, naming the file.
TEST(ImageIo, DamagedExrHeadersAreRefusedBeforeReading) {
  test::TempDir dir;
  write_exr(dir / "good.exr", ramp(4, 4, 1), {"Y"}, {{"note", "hello"}}, ExrCompression::none);
  const std::string good = bytes_of(dir / "good.exr");
  const auto refused = [&](const std::string& name, const std::string& bytes, const std::string& expected) {
    const fs::path path = write_bytes(dir / name, bytes);
    const auto t0 = std::chrono::steady_clock::now();
    const std::string e = test::error_of([&] { read_exr_float(path, {"Y"}); });
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0) << name;
    EXPECT_NE(e.find(path.string()), std::string::npos) << name << ": " << e;
    EXPECT_NE(e.find(expected), std::string::npos) << name << ": " << e;
  };
  // dataWindow: name, type "box2i", size 16, then xmin, ymin, xmax, ymax.
  const std::size_t window = good.find(std::string("dataWindow\0box2i\0", 17));
  ASSERT_NE(window, std::string::npos);
  std::string huge = good;
  const std::int32_t side = 19999;
  std::memcpy(huge.data() + window + 17 + 4 + 8, &side, 4);
  std::memcpy(huge.data() + window + 17 + 4 + 12, &side, 4);
  refused("huge_window.exr", huge, "more than a file of");
  std::string inverted = good;
  const std::int32_t below = -5;
  std::memcpy(inverted.data() + window + 17 + 4 + 8, &below, 4);
  refused("inverted_window.exr", inverted, "expected sides of 1 to");
  // A string attribute whose size claims 2 GB.
  const std::size_t note = good.find(std::string("note\0string\0", 12));
  ASSERT_NE(note, std::string::npos);
  std::string long_attribute = good;
  const std::int32_t claim = 0x7fffffff;
  std::memcpy(long_attribute.data() + note + 12, &claim, 4);
  refused("long_attribute.exr", long_attribute, "attribute 'note' (string) claims 2147483647 bytes");
  refused("truncated.exr", good.substr(0, note + 8), "truncated");
  // Sizes that disagree with what OpenEXR reads (found by fuzzing: OpenEXR
  // reads a channel list up to its end marker and a box2i as 16 bytes, then
  // takes the bytes after as the next attribute's size).
  const std::size_t channels = good.find(std::string("channels\0chlist\0", 16));
  ASSERT_NE(channels, std::string::npos);
  std::int32_t list_size = 0;
  std::memcpy(&list_size, good.data() + channels + 16, 4);
  std::string short_list = good;
  const std::int32_t shorter = list_size - 4;
  std::memcpy(short_list.data() + channels + 16, &shorter, 4);
  refused("short_channel_list.exr", short_list, "attribute 'channels' (chlist): a channel reaches past its size");
  std::string small_box = good;
  const std::int32_t twelve = 12;
  std::memcpy(small_box.data() + window + 17, &twelve, 4);
  refused("small_box.exr", small_box, "attribute 'dataWindow' (box2i) declares 12 bytes, its type has 16");
  std::string multipart = good;
  multipart[5] = char(multipart[5] | 0x10);
  refused("multipart.exr", multipart, "multi-part");
  refused("not_exr.exr", "hello, world", "no OpenEXR magic number");
}

TEST(ImageIo, DamagedPngHeadersAreRefusedBeforeDecoding) {
  test::TempDir dir;
  write_png(dir / "good.png", ramp(8, 8, 3));
  EXPECT_EQ(read_picture(dir / "good.png").width, 8);
  const std::string good = bytes_of(dir / "good.png");
  const auto with_size = [&](std::uint32_t w, std::uint32_t h) {
    std::string b = good;
    for (int k = 0; k < 4; ++k) {
      b[std::size_t(16 + k)] = char(w >> (24 - 8 * k));
      b[std::size_t(20 + k)] = char(h >> (24 - 8 * k));
    }
    return b;
  };
  const std::string big = test::error_of([&] { read_picture(write_bytes(dir / "big.png", with_size(65536, 65536))); });
  EXPECT_NE(big.find("big.png: PNG of 65536 x 65536 pixels is more than a file of"), std::string::npos) << big;
  const std::string wide = test::error_of([&] { read_picture(write_bytes(dir / "wide.png", with_size(70000, 1))); });
  EXPECT_NE(wide.find("wide.png: PNG of 70000 x 1 pixels, expected sides of 1 to 65536"), std::string::npos) << wide;
  const std::string junk = test::error_of([&] { read_picture(write_bytes(dir / "junk.png", "not a picture")); });
  EXPECT_NE(junk.find("junk.png: not a readable image"), std::string::npos) << junk;
}

}  // namespace
}  // namespace biscale
