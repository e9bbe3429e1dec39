#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "uvbrush/remesh/geometry_image.h"

namespace uvbrush::io {

/// An 8-bit RGB image, row-major from the top-left.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3
  Image() = default;
  Image(int w, int h, std::uint8_t fill = 255) : width(w), height(h), rgb(static_cast<size_t>(w) * h * 3, fill) {}
  std::uint8_t* at(int x, int y) { return &rgb[(static_cast<size_t>(y) * width + x) * 3]; }
};

/// PNG through stb_image_write, written atomically. Throws IoError.
void write_png(const std::string& path, const Image& image);
/// PNG bytes in memory (for the report's data URIs).
std::string png_bytes(const Image& image);

/// A geometry image as files: PATH (16-bit RGB PNG of positions normalised to their bounding box),
/// PATH + ".json" (the box and n), PATH + ".f32" (raw little-endian float32 xyz, n^2 samples,
/// row-major from UV (0,0)) and PATH + ".normals.png" (8-bit normal map). Throws IoError.
void write_geometry_image(const std::string& path, const GeometryImage& image);
/// The PATH part of write_geometry_image() in memory: 16-bit RGB PNG of the positions.
std::string geometry_image_png(const GeometryImage& image);

}  // namespace uvbrush::io
