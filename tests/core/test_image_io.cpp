#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <tuple>

#include "../common/test_util.hpp"
#include "biscale/core/atomic_file.hpp"
#include "biscale/core/error.hpp"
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
  // Found by fuzz.exr: a 52430 x 1 window about 10^9 pixels from the origin
  // in both axes, which put the frame buffer's base address out of range.
  // Refused or read, but never undefined (the sanitizer configuration checks).
  const std::string far_window(
      "\x76\x2f\x31\x01\x02\x00\x00\x00\x63\x68\x61\x6e\x6e\x65\x6c\x73\x00\x63\x68\x6c\x69\x73\x74\x00"
      "\x4d\x00\x00\x00\x42\x00\x02\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x01\x00\x00\x00\x47\x00"
      "\x02\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x01\x00\x00\x00\x52\x00\x02\x00\x00\x00\x00\x00"
      "\x00\x00\x01\x00\x00\x00\x01\x00\x00\x00\x76\x61\x6c\x69\x64\x00\x02\x00\x00\x00\x00\x00\x00\x00"
      "\x01\x00\x00\x00\x01\x00\x00\x00\x00\x63\x6f\x6d\x70\x72\x65\x73\x73\x69\x6f\x6e\x00\x63\x6f\x6d"
      "\x70\x72\x65\x73\x73\x69\x6f\x6e\x00\x01\x00\x00\x00\x00\x64\x61\x74\x61\x57\x69\x6e\x64\x6f\x77"
      "\x00\x62\x6f\x78\x32\x69\x00\x10\x00\x00\x00\x00\x00\xcc\x3e\xcd\xcc\xcc\x3e\xcd\xcc\xcc\x3e\xcd"
      "\xcc\xcc\x3e\x00\x00\x00\x00\xcd\xcc\xcc\x3d\xcd\xcc\x4c\x3e\x9a\x99\x99\x3e\xcd\xcc\xcc\x3e\x00"
      "\x00\x80\x3f\x00\x00\x00\x00\x00\x00\x80\x3a\x3f\x00\x00\x80\x3f\x00\x00\x00\x00\x03\x00\x00\x00"
      "\x50\x00\x00\x00\xcd\xcc\x4c\x3d\xcd\xcc\x4c\x3d\xcd\xcc\x4c\x3d\xcd\xcc\x00\xcd\xcc\xcc\x3d\xcd"
      "\xcc\x4c\x3e\x9a\x99\x99\x00\x00\x60\x30\x00\x5a\xc4\x7e\x00\x00\x00\x80\x3f\x00\x00\x80\x3f\x00"
      "\x00\x00\x00\x00\x00\x80\x3f",
      271);
  try {
    (void)read_exr_float(write_bytes(dir / "far.exr", far_window), {"R"});
  } catch (const Error&) {
  }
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
  EXPECT_NE(junk.find("junk.png: not a PNG, JPEG or TIFF picture"), std::string::npos) << junk;
}

TEST(ImageIo, OnlyPngJpegAndTiffPicturesAreDecodedAndTheirSizesChecked) {
  test::TempDir dir;
  // Written by OpenCV (libjpeg, libtiff), they read back.
  const cv::Mat grey(6, 10, CV_8UC1, cv::Scalar(128));
  ASSERT_TRUE(cv::imwrite((dir / "good.jpg").string(), grey));
  ASSERT_TRUE(cv::imwrite((dir / "good.tif").string(), grey));
  EXPECT_EQ(read_picture(dir / "good.jpg").width, 10);
  EXPECT_EQ(read_picture(dir / "good.tif").height, 6);
  // A JPEG whose frame header claims 60000 x 60000 pixels in a small file.
  std::string jpeg = bytes_of(dir / "good.jpg");
  const std::size_t sof = jpeg.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  for (const std::size_t at : {sof + 5, sof + 7}) {
    jpeg[at] = char(60000 >> 8);
    jpeg[at + 1] = char(60000 & 0xFF);
  }
  const std::string big_jpeg = test::error_of([&] { read_picture(write_bytes(dir / "big.jpg", jpeg)); });
  EXPECT_NE(big_jpeg.find("big.jpg: JPEG of 60000 x 60000 pixels is more than a file of"), std::string::npos)
      << big_jpeg;
  // A little-endian TIFF directory by hand: width, length, bits, samples.
  const auto tiff = [](std::uint32_t w, std::uint32_t h, std::uint32_t ifd) {
    std::string t("II*\0", 4);
    const auto put = [&](std::uint64_t v, int n) {
      for (int k = 0; k < n; ++k) t += char(v >> (8 * k));
    };
    put(ifd, 4);
    put(4, 2);
    for (const auto& [tag, type, value] : {std::tuple{256u, 4u, w}, {257u, 4u, h}, {258u, 3u, 8u}, {277u, 3u, 1u}}) {
      put(tag, 2);
      put(type, 2);
      put(1, 4);
      put(value, 4);
    }
    put(0, 4);
    return t;
  };
  const std::string big_tiff =
      test::error_of([&] { read_picture(write_bytes(dir / "big.tif", tiff(60000, 60000, 8))); });
  EXPECT_NE(big_tiff.find("big.tif: TIFF of 60000 x 60000 pixels is more than a file of 62 bytes"), std::string::npos)
      << big_tiff;
  std::string deep = tiff(1, 1, 8);  // one pixel of 2^32 - 1 samples of 2^32 - 1 bits
  for (const std::size_t entry : {2u, 3u}) deep.replace(8 + 2 + 12 * entry + 8, 4, "\xff\xff\xff\xff", 4);
  for (const std::size_t entry : {2u, 3u}) deep.replace(8 + 2 + 12 * entry + 2, 2, "\x04\x00", 2);  // LONG
  const std::string deep_error = test::error_of([&] { read_picture(write_bytes(dir / "deep.tif", deep)); });
  EXPECT_NE(deep_error.find("deep.tif: TIFF of 1 x 1 pixels is more than a file of 62 bytes"), std::string::npos)
      << deep_error;
  const std::string lost = test::error_of([&] { read_picture(write_bytes(dir / "lost.tif", tiff(8, 8, 4000))); });
  EXPECT_NE(lost.find("lost.tif: TIFF of 0 x 0 pixels"), std::string::npos) << lost;
  // Found by fuzz.picture: neither a JPEG (its first byte is 0xFB) nor any
  // other picture, it carries "DICM" at byte 128, and OpenCV's DICOM decoder
  // (GDCM) aborted the process on it.
  const std::string dicom_like(
      "\xfb\xd8\xff\xe0\x00\x10\x4a\x46\x49\x46\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00\xff\xdb\x00\x43"
      "\x00\x03\x02\x02\x02\x02\x02\x03\x25\x02\x02\x02\x03\x03\x03\x03\x04\x06\x04\x04\x04\x04\x0e\x03"
      "\x00\x00\x00\x00\x00\x00\x29\x0a\x0a\x09\x08\x09\x09\x0a\x0f\x0c\x0a\x0b\x0e\x0b\x09\x09\x0d\x11"
      "\x0d\x0e\x0f\x10\x10\x11\x10\x0a\x2e\x0c\x12\x13\x12\x10\x13\x0f\x10\x10\x10\xff\xc0\x00\x0b\x08"
      "\x08\xc0\x00\x40\x01\x01\x11\x00\xff\xff\xda\x00\x08\x01\x01\x00\x00\x00\x4c\x00\x00\x2d\x00\x00"
      "\x00\x00\x00\x00\xdd\x47\xee\x00\x44\x49\x43\x4d\x54\x73\x60",
      135);
  const std::string crash = test::error_of([&] { read_picture(write_bytes(dir / "crash.jpg", dicom_like)); });
  EXPECT_NE(crash.find("crash.jpg: not a PNG, JPEG or TIFF picture"), std::string::npos) << crash;
  // Other formats OpenCV would decode are refused before any decoder runs.
  for (const std::string& other : {std::string("GIF89a\x08\x00\x08\x00"), std::string("#?RADIANCE\n"),
                                   std::string("BM\x3e\x00\x00\x00\x00\x00"), std::string("P5\n8 8\n255\n")}) {
    const std::string e = test::error_of([&] { read_picture(write_bytes(dir / "other.png", other)); });
    EXPECT_NE(e.find("other.png: not a PNG, JPEG or TIFF picture"), std::string::npos) << e;
  }
}

}  // namespace
}  // namespace biscale
