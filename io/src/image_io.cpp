#include "uvbrush/io/image_io.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "uvbrush/errors.h"
#include "uvbrush/io/mesh_io.h"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image_write.h>

namespace uvbrush::io {

std::string png_bytes(const Image& image) {
  std::string out;
  auto sink = [](void* ctx, void* data, int size) { static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size); };
  if (!stbi_write_png_to_func(sink, &out, image.width, image.height, 3, image.rgb.data(), image.width * 3))
    throw IoError("png: encoding failed");
  return out;
}

void write_png(const std::string& path, const Image& image) { write_file_atomic(path, png_bytes(image)); }

namespace {

std::string png16(int w, int h, const std::vector<std::uint16_t>& rgb) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) throw IoError("png: cannot create the encoder");
  std::string out;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw IoError("png: 16-bit encoding failed");
  }
  png_set_write_fn(
      png, &out, [](png_structp p, png_bytep data, png_size_t n) { static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<const char*>(data), n); },
      nullptr);
  png_set_IHDR(png, info, w, h, 16, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  std::vector<std::uint8_t> row(static_cast<size_t>(w) * 6);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w * 3; ++x) {
      const std::uint16_t v = rgb[static_cast<size_t>(y) * w * 3 + x];
      row[2 * x] = static_cast<std::uint8_t>(v >> 8);  // PNG stores 16-bit samples big-endian
      row[2 * x + 1] = static_cast<std::uint8_t>(v & 0xff);
    }
    png_write_row(png, row.data());
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

}  // namespace

std::string geometry_image_png(const GeometryImage& gi) {
  const int n = gi.n;
  const Eigen::RowVector3d lo = gi.positions.colwise().minCoeff(), hi = gi.positions.colwise().maxCoeff();
  const Eigen::RowVector3d span = (hi - lo).cwiseMax(1e-300);
  std::vector<std::uint16_t> rgb(static_cast<size_t>(n) * n * 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) {
        const double t = (gi.positions(j * n + i, c) - lo(c)) / span(c);
        rgb[(static_cast<size_t>(n - 1 - j) * n + i) * 3 + c] = static_cast<std::uint16_t>(std::lround(std::clamp(t, 0.0, 1.0) * 65535));
      }
  return png16(n, n, rgb);
}

void write_geometry_image(const std::string& path, const GeometryImage& gi) {
  const int n = gi.n;
  const Eigen::RowVector3d lo = gi.positions.colwise().minCoeff(), hi = gi.positions.colwise().maxCoeff();
  Image normals(n, n);
  std::string raw(static_cast<size_t>(n) * n * 12, '\0');
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int g = j * n + i;
      const int y = n - 1 - j;  // image rows from the top; UV v grows upwards
      for (int c = 0; c < 3; ++c) {
        normals.at(i, y)[c] = static_cast<std::uint8_t>(std::lround(std::clamp(0.5 + 0.5 * gi.normals(g, c), 0.0, 1.0) * 255));
        const float f = static_cast<float>(gi.positions(g, c));
        std::memcpy(&raw[(static_cast<size_t>(g) * 3 + c) * 4], &f, 4);
      }
    }
  write_file_atomic(path, geometry_image_png(gi));
  nlohmann::json side{{"n", n},
                      {"bbox_min", {lo(0), lo(1), lo(2)}},
                      {"bbox_max", {hi(0), hi(1), hi(2)}},
                      {"encoding", "16-bit RGB = (xyz - bbox_min) / (bbox_max - bbox_min) * 65535; row 0 = v = 1"},
                      {"raw", path + ".f32"}};
  write_file_atomic(path + ".json", side.dump(2) + "\n");
  write_file_atomic(path + ".f32", raw);
  write_png(path + ".normals.png", normals);
}

namespace {
// The extension of `path`, lower case, with its dot ("" when none).
std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}
}  // namespace

void check_geometry_image_path(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".png" || ext == ".exr") return;
  throw InvalidOption(path + ": cannot write a geometry image as '" + (ext.empty() ? std::string("(no extension)") : ext) +
                      "' (uvbrush writes .png, with .json/.f32/.normals.png beside it, or .exr, with .normals.exr)");
}

void write_geometry_image_file(const std::string& path, const GeometryImage& image) {
  check_geometry_image_path(path);
  if (lower_extension(path) == ".exr") {
    const std::string stem = path.substr(0, path.size() - 4);
    write_geometry_image_exr(path, stem + ".normals.exr", image);
  } else {
    write_geometry_image(path, image);
  }
}

}  // namespace uvbrush::io
