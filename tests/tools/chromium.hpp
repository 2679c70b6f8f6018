#pragma once
// Headless Chromium for the report tests: the DOM after Chromium parsed the page
// (--dump-dom) and a screenshot (--screenshot) decoded to RGB, so a test can count what was
// really rendered. PNG decoding uses zlib's uncompress(), looked up at run time in
// libz.so.1 (Chromium itself needs it), so the tests link nothing new.
// Tests that use it start with GRAINCAL_REQUIRE_PEER("chromium") (tests/test_data.hpp).
#include <dlfcn.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "tests/tools/run_command.hpp"

namespace graincal::test {

// chromium --headless ... ACTION file://HTML, with a throwaway profile; stderr dropped
// (headless Chromium complains about D-Bus), stdout returned.
inline graincal::testing::CommandResult run_chromium(const std::string& action, const std::filesystem::path& html) {
  const std::string url = "file://" + std::filesystem::absolute(html).string();
  const std::string cmd =
      "U=$(mktemp -d) && timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-background-networking "
      "--disable-component-update --disable-sync --no-first-run --user-data-dir=\"$U\" " +
      action + " '" + url + "' 2>/dev/null; rc=$?; rm -rf \"$U\"; exit $rc";
  return graincal::testing::run_shell(cmd);
}

inline std::string chromium_dom(const std::filesystem::path& html) { return run_chromium("--dump-dom", html).output; }

// Writes png (width x height window); true when the file is there.
inline bool chromium_screenshot(const std::filesystem::path& html, const std::filesystem::path& png, int width,
                                int height) {
  std::filesystem::remove(png);
  run_chromium("--screenshot='" + std::filesystem::absolute(png).string() + "' --window-size=" + std::to_string(width) +
                   "," + std::to_string(height) + " --hide-scrollbars",
               html);
  return std::filesystem::is_regular_file(png);
}

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // 3 bytes per pixel, row by row
  std::array<int, 3> at(int x, int y) const {
    const std::size_t i = 3 * (std::size_t(y) * std::size_t(width) + std::size_t(x));
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

namespace detail {
using UncompressFn = int (*)(unsigned char*, unsigned long*, const unsigned char*, unsigned long);
using CompressFn = int (*)(unsigned char*, unsigned long*, const unsigned char*, unsigned long);
using Crc32Fn = unsigned long (*)(unsigned long, const unsigned char*, unsigned int);
inline void* zlib() {
  static void* handle = ::dlopen("libz.so.1", RTLD_NOW | RTLD_LOCAL);
  return handle;
}
inline std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]);
}
inline void put32(std::string& s, std::uint32_t v) {
  for (int k = 3; k >= 0; --k) s += char((v >> (8 * k)) & 0xff);
}
}  // namespace detail

// 8-bit RGB or RGBA, non-interlaced PNG (what Chromium writes). nullopt with `why` otherwise.
inline std::optional<Image> read_png(const std::filesystem::path& path, std::string* why) {
  auto fail = [&](const std::string& w) -> std::optional<Image> {
    if (why) *why = path.string() + ": " + w;
    return std::nullopt;
  };
  void* z = detail::zlib();
  if (!z) return fail("libz.so.1 not found");
  auto uncompress = reinterpret_cast<detail::UncompressFn>(::dlsym(z, "uncompress"));
  if (!uncompress) return fail("no uncompress() in libz.so.1");
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 33 || bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) return fail("not a PNG");
  Image img;
  int channels = 0;
  std::string idat;
  for (std::size_t at = 8; at + 12 <= bytes.size();) {
    const std::uint32_t len = detail::be32(b + at);
    const std::string type = bytes.substr(at + 4, 4);
    if (at + 12 + len > bytes.size()) return fail("truncated chunk " + type);
    const unsigned char* data = b + at + 8;
    if (type == "IHDR") {
      img.width = int(detail::be32(data));
      img.height = int(detail::be32(data + 4));
      if (data[8] != 8 || data[12] != 0) return fail("not 8-bit non-interlaced");
      channels = data[9] == 6 ? 4 : data[9] == 2 ? 3 : 0;
      if (!channels) return fail("colour type " + std::to_string(data[9]) + " (want RGB or RGBA)");
    } else if (type == "IDAT") {
      idat.append(reinterpret_cast<const char*>(data), len);
    } else if (type == "IEND") {
      break;
    }
    at += 12 + len;
  }
  if (!channels || img.width <= 0 || img.height <= 0) return fail("no IHDR");
  const std::size_t stride = std::size_t(img.width) * std::size_t(channels);
  std::vector<unsigned char> raw((stride + 1) * std::size_t(img.height));
  unsigned long raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, reinterpret_cast<const unsigned char*>(idat.data()), idat.size()) != 0 ||
      raw_len != raw.size())
    return fail("image data does not inflate to its size");
  std::vector<unsigned char> prev(stride, 0), cur(stride);
  img.rgb.resize(3 * std::size_t(img.width) * std::size_t(img.height));
  for (int y = 0; y < img.height; ++y) {
    const unsigned char* line = raw.data() + std::size_t(y) * (stride + 1);
    const int filter = line[0];
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= std::size_t(channels) ? cur[i - channels] : 0, up = prev[i],
                c = i >= std::size_t(channels) ? prev[i - channels] : 0;
      int pred = 0;
      switch (filter) {
        case 0: pred = 0; break;
        case 1: pred = a; break;
        case 2: pred = up; break;
        case 3: pred = (a + up) / 2; break;
        case 4: {
          const int p = a + up - c, pa = std::abs(p - a), pb = std::abs(p - up), pc = std::abs(p - c);
          pred = pa <= pb && pa <= pc ? a : pb <= pc ? up : c;
          break;
        }
        default: return fail("bad filter type " + std::to_string(filter));
      }
      cur[i] = static_cast<unsigned char>(line[1 + i] + pred);
    }
    for (int x = 0; x < img.width; ++x)
      for (int k = 0; k < 3; ++k)
        img.rgb[3 * (std::size_t(y) * std::size_t(img.width) + std::size_t(x)) + std::size_t(k)] =
            cur[std::size_t(x) * std::size_t(channels) + std::size_t(k)];
    prev.swap(cur);
  }
  return img;
}

// A solid-colour RGB PNG of width x height (to put a known image into a report).
inline bool write_solid_png(const std::filesystem::path& path, int width, int height, std::array<int, 3> colour) {
  void* z = detail::zlib();
  if (!z) return false;
  auto compress = reinterpret_cast<detail::CompressFn>(::dlsym(z, "compress"));
  auto crc32 = reinterpret_cast<detail::Crc32Fn>(::dlsym(z, "crc32"));
  if (!compress || !crc32) return false;
  std::vector<unsigned char> raw;
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);
    for (int x = 0; x < width; ++x)
      for (int k = 0; k < 3; ++k) raw.push_back(static_cast<unsigned char>(colour[std::size_t(k)]));
  }
  std::vector<unsigned char> packed(raw.size() + raw.size() / 100 + 64);
  unsigned long packed_len = packed.size();
  if (compress(packed.data(), &packed_len, raw.data(), raw.size()) != 0) return false;
  std::string png = "\x89PNG\r\n\x1a\n";
  auto chunk = [&](const std::string& type, const std::string& data) {
    detail::put32(png, std::uint32_t(data.size()));
    const std::string td = type + data;
    png += td;
    detail::put32(png, std::uint32_t(crc32(0, reinterpret_cast<const unsigned char*>(td.data()), unsigned(td.size()))));
  };
  std::string ihdr;
  detail::put32(ihdr, std::uint32_t(width));
  detail::put32(ihdr, std::uint32_t(height));
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit RGB, deflate, no filter method, no interlace
  chunk("IHDR", ihdr);
  chunk("IDAT", std::string(reinterpret_cast<const char*>(packed.data()), packed_len));
  chunk("IEND", "");
  std::ofstream out(path, std::ios::binary);
  out << png;
  return bool(out);
}

// Pixels within `tolerance` of `colour` per channel; and pixels that are not (near) white.
inline std::size_t count_colour(const Image& img, std::array<int, 3> colour, int tolerance = 3) {
  std::size_t n = 0;
  for (std::size_t i = 0; i + 2 < img.rgb.size(); i += 3)
    n += std::abs(img.rgb[i] - colour[0]) <= tolerance && std::abs(img.rgb[i + 1] - colour[1]) <= tolerance &&
         std::abs(img.rgb[i + 2] - colour[2]) <= tolerance;
  return n;
}
inline std::size_t count_not_white(const Image& img) {
  std::size_t n = 0;
  for (std::size_t i = 0; i + 2 < img.rgb.size(); i += 3) n += img.rgb[i] < 245 || img.rgb[i + 1] < 245 || img.rgb[i + 2] < 245;
  return n;
}

}  // namespace graincal::test
