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

/// Geometry image files chosen by PATH's extension (case-insensitive): ".png" writes the
/// write_geometry_image() set, ".exr" the OpenEXR pair of write_geometry_image_exr() (positions at
/// PATH, normals at PATH without ".exr" + ".normals.exr"). Throws InvalidOption for any other
/// extension (check_geometry_image_path() says so before any work is done), IoError on failure.
void write_geometry_image_file(const std::string& path, const GeometryImage& image);
void check_geometry_image_path(const std::string& path);

/// A geometry image as OpenEXR files through the OpenEXR library: 32-bit float RGB (ZIP
/// compression) of the positions at `positions_path` and, unless `normals_path` is empty, of the
/// unit normals; pixel (x, y) is the sample at UV (x / (n - 1), 1 - y / (n - 1)) (row 0 = v = 1, as
/// in the PNG). Written atomically; throws IoError.
void write_geometry_image_exr(const std::string& positions_path, const std::string& normals_path,
                              const GeometryImage& image);
/// OpenEXR bytes of a float RGB image (rows from the top, width * height * 3 floats).
std::string exr_rgb_bytes(int width, int height, const std::vector<float>& rgb, const std::string& comment = "");
/// The same images as NumPy .npy arrays of shape (n, n, 3), float32, rows as in the EXR.
void write_geometry_image_npy(const std::string& positions_path, const std::string& normals_path,
                              const GeometryImage& image);
/// .npy (format 1.0) bytes of a C-ordered float32 array.
std::string npy_f32_bytes(const std::vector<int>& shape, const std::vector<float>& data);

}  // namespace uvbrush::io
