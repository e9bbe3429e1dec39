// Geometry images as OpenEXR (32-bit float RGB through the OpenEXR library) and NumPy .npy files.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStdIO.h>
#include <OpenEXR/ImfStringAttribute.h>

#include <bit>
#include <cstring>
#include <string>
#include <vector>

#include "uvbrush/errors.h"
#include "uvbrush/io/image_io.h"
#include "uvbrush/io/mesh_io.h"

namespace uvbrush::io {
namespace {

/// n^2 x 3 samples (row-major j * n + i, j = v) as image rows from the top (row 0 = v = 1).
std::vector<float> image_rows(const Eigen::MatrixX3d& samples, int n) {
  std::vector<float> rgb(static_cast<size_t>(n) * n * 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c)
        rgb[(static_cast<size_t>(n - 1 - j) * n + i) * 3 + c] = static_cast<float>(samples(j * n + i, c));
  return rgb;
}

}  // namespace

std::string exr_rgb_bytes(int width, int height, const std::vector<float>& rgb, const std::string& comment) {
  if (width <= 0 || height <= 0 || rgb.size() != static_cast<size_t>(width) * height * 3)
    throw InvalidInput("exr: need width * height * 3 floats");
  try {
    Imf::Header header(width, height);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    if (!comment.empty()) header.insert("comments", Imf::StringAttribute(comment));
    Imf::StdOSStream os;
    {
      Imf::OutputFile file(os, header, 1);  // one thread: a batch runs one mesh per core
      Imf::FrameBuffer fb;
      const size_t xs = 3 * sizeof(float), ys = xs * width;
      char* base = const_cast<char*>(reinterpret_cast<const char*>(rgb.data()));
      fb.insert("R", Imf::Slice(Imf::FLOAT, base, xs, ys));
      fb.insert("G", Imf::Slice(Imf::FLOAT, base + sizeof(float), xs, ys));
      fb.insert("B", Imf::Slice(Imf::FLOAT, base + 2 * sizeof(float), xs, ys));
      file.setFrameBuffer(fb);
      file.writePixels(height);
    }
    return os.str();
  } catch (const std::exception& e) {
    throw IoError(std::string("exr: ") + e.what());
  }
}

void write_geometry_image_exr(const std::string& positions_path, const std::string& normals_path,
                              const GeometryImage& gi) {
  const std::string layout = "uvbrush geometry image, n = " + std::to_string(gi.n) +
                             "; pixel (x, y) = sample at UV (x / (n - 1), 1 - y / (n - 1))";
  write_file_atomic(positions_path, exr_rgb_bytes(gi.n, gi.n, image_rows(gi.positions, gi.n), layout + "; RGB = xyz"));
  if (!normals_path.empty())
    write_file_atomic(normals_path, exr_rgb_bytes(gi.n, gi.n, image_rows(gi.normals, gi.n), layout + "; RGB = unit normal"));
}

std::string npy_f32_bytes(const std::vector<int>& shape, const std::vector<float>& data) {
  size_t count = 1;
  std::string dims;
  for (int d : shape) count *= static_cast<size_t>(d), dims += std::to_string(d) + ", ";
  if (count != data.size()) throw InvalidInput("npy: shape does not match the data");
  if (shape.size() > 1) dims.resize(dims.size() - 2);
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  // Format 1.0: magic, version, a little-endian u16 header length; the whole preamble is padded
  // with spaces to a multiple of 64 bytes and ends in a newline.
  const size_t preamble = 10 + header.size() + 1;
  header.append((64 - preamble % 64) % 64, ' ');
  header += '\n';
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>((header.size() >> 8) & 0xff);
  out += header;
  const size_t at = out.size();
  out.resize(at + data.size() * sizeof(float));
  static_assert(std::endian::native == std::endian::little, "the .npy header says '<f4'");
  std::memcpy(out.data() + at, data.data(), data.size() * sizeof(float));
  return out;
}

void write_geometry_image_npy(const std::string& positions_path, const std::string& normals_path,
                              const GeometryImage& gi) {
  write_file_atomic(positions_path, npy_f32_bytes({gi.n, gi.n, 3}, image_rows(gi.positions, gi.n)));
  if (!normals_path.empty()) write_file_atomic(normals_path, npy_f32_bytes({gi.n, gi.n, 3}, image_rows(gi.normals, gi.n)));
}

}  // namespace uvbrush::io
