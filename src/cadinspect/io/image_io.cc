#include "cadinspect/io/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <regex>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {

namespace fs = std::filesystem;

cv::Mat ReadGreyImage(const fs::path& path, int expected_width, int expected_height,
                      const std::string& json_file, const std::string& key) {
  const std::string bytes = ReadFileToString(path);
  const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
  cv::Mat image;
  try {
    image = cv::imdecode(raw, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) throw InputError(path.string(), "", "not a readable PNG or JPEG image");
  if (image.depth() != CV_8U)
    throw InputError(path.string(), "", "expected an 8-bit grey or RGB image");
  if (image.channels() == 3) {
    cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, image, cv::COLOR_BGRA2GRAY);
  } else if (image.channels() != 1) {
    throw InputError(path.string(), "", "expected an 8-bit grey or RGB image");
  }
  if ((expected_width > 0 && image.cols != expected_width) ||
      (expected_height > 0 && image.rows != expected_height)) {
    throw InputError(json_file.empty() ? path.string() : json_file, key,
                     "image " + path.filename().string() + " is " + std::to_string(image.cols) +
                         "x" + std::to_string(image.rows) + ", expected " +
                         std::to_string(expected_width) + "x" + std::to_string(expected_height) +
                         " as its camera says");
  }
  return image;
}

void WriteImage(const fs::path& path, const cv::Mat& image) {
  CADINSPECT_CHECK(!image.empty()) << "empty image for " << path;
  std::vector<uchar> encoded;
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
  CADINSPECT_CHECK(extension == ".png" || extension == ".jpg" || extension == ".jpeg")
      << "unsupported image extension " << extension;
  if (!cv::imencode(extension, image, encoded))
    throw RuntimeError(path.string() + ": could not encode the image");
  WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(encoded.data()),
                                             encoded.size()));
}

namespace {

std::string NpyDescr(int depth) {
  switch (depth) {
    case CV_32F: return "<f4";
    case CV_32S: return "<i4";
    case CV_8U: return "|u1";
    case CV_16U: return "<u2";
    case CV_64F: return "<f8";
  }
  CADINSPECT_CHECK(false) << "unsupported NPY element type";
  return "";
}

int DepthFromDescr(const std::string& descr) {
  if (descr == "<f4") return CV_32F;
  if (descr == "<i4") return CV_32S;
  if (descr == "|u1") return CV_8U;
  if (descr == "<u2") return CV_16U;
  if (descr == "<f8") return CV_64F;
  return -1;
}

}  // namespace

void WriteNpy(const fs::path& path, const cv::Mat& array) {
  CADINSPECT_CHECK(!array.empty() && array.dims == 2);
  const cv::Mat data = array.isContinuous() ? array : array.clone();
  std::string shape = "(" + std::to_string(data.rows) + ", " + std::to_string(data.cols);
  if (data.channels() > 1) shape += ", " + std::to_string(data.channels());
  shape += ")";
  std::string header = "{'descr': '" + NpyDescr(data.depth()) +
                       "', 'fortran_order': False, 'shape': " + shape + ", }";
  const std::size_t preamble = 10;
  const std::size_t total = ((preamble + header.size() + 1 + 63) / 64) * 64;
  header.append(total - preamble - header.size() - 1, ' ');
  header += '\n';
  std::string bytes = "\x93NUMPY";
  bytes += '\x01';
  bytes += '\x00';
  const auto header_length = static_cast<std::uint16_t>(header.size());
  bytes += static_cast<char>(header_length & 0xff);
  bytes += static_cast<char>(header_length >> 8);
  bytes += header;
  bytes.append(reinterpret_cast<const char*>(data.data), data.total() * data.elemSize());
  WriteFileAtomically(path, bytes);
}

cv::Mat ReadNpy(const fs::path& path) {
  const std::string bytes = ReadFileToString(path);
  const std::string file = path.string();
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0)
    throw InputError(file, "", "not an NPY file");
  const std::size_t header_length =
      static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  if (bytes.size() < 10 + header_length) throw InputError(file, "", "truncated NPY header");
  const std::string header = bytes.substr(10, header_length);
  std::smatch match;
  if (!std::regex_search(header, match, std::regex("'descr': *'([^']+)'")))
    throw InputError(file, "descr", "missing element type");
  const int depth = DepthFromDescr(match[1]);
  if (depth < 0) throw InputError(file, "descr", "unsupported element type " + match[1].str());
  if (header.find("'fortran_order': False") == std::string::npos)
    throw InputError(file, "fortran_order", "expected C order");
  if (!std::regex_search(header, match, std::regex("'shape': *\\(([0-9]+), *([0-9]+)(, *([0-9]+))?")))
    throw InputError(file, "shape", "expected a 2D or 3D shape");
  const int rows = std::stoi(match[1]);
  const int cols = std::stoi(match[2]);
  const int channels = match[4].matched ? std::stoi(match[4]) : 1;
  if (rows <= 0 || cols <= 0 || channels <= 0 || channels > 4)
    throw InputError(file, "shape", "unsupported shape");
  cv::Mat array(rows, cols, CV_MAKETYPE(depth, channels));
  const std::size_t expected = array.total() * array.elemSize();
  if (bytes.size() != 10 + header_length + expected)
    throw InputError(file, "", "data size does not match the shape");
  std::memcpy(array.data, bytes.data() + 10 + header_length, expected);
  return array;
}

cv::Mat DepthToVisual16(const cv::Mat& depth) {
  CADINSPECT_CHECK_EQ(depth.type(), CV_32F);
  double low = 0, high = 0;
  const cv::Mat valid = depth > 0;
  cv::minMaxLoc(depth, &low, &high, nullptr, nullptr, valid);
  cv::Mat out(depth.size(), CV_16U, cv::Scalar(0));
  if (high <= low) high = low + 1;
  for (int r = 0; r < depth.rows; ++r) {
    const float* in = depth.ptr<float>(r);
    auto* o = out.ptr<std::uint16_t>(r);
    for (int c = 0; c < depth.cols; ++c) {
      if (in[c] > 0)  // near is bright
        o[c] = static_cast<std::uint16_t>(1000 + 64000.0 * (high - in[c]) / (high - low));
    }
  }
  return out;
}

cv::Mat PartIdToColour(const cv::Mat& part_id) {
  CADINSPECT_CHECK_EQ(part_id.type(), CV_32S);
  cv::Mat out(part_id.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int r = 0; r < part_id.rows; ++r) {
    const int* in = part_id.ptr<int>(r);
    auto* o = out.ptr<cv::Vec3b>(r);
    for (int c = 0; c < part_id.cols; ++c) {
      if (in[c] < 0) continue;
      const std::uint32_t h = static_cast<std::uint32_t>(in[c] + 1) * 2654435761u;
      o[c] = cv::Vec3b(64 + (h & 0xbf), 64 + ((h >> 8) & 0xbf), 64 + ((h >> 16) & 0xbf));
    }
  }
  return out;
}

cv::Mat GreyToByte(const cv::Mat& grey) {
  cv::Mat out;
  grey.convertTo(out, CV_8U, 255.0);
  return out;
}

}  // namespace cadinspect
