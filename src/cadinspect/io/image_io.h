// Images and raw buffers on disk: PNG/JPEG through OpenCV, NPY arrays (numpy's format,
// readable by numpy.load) for float and integer buffers. Writes are atomic.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>

namespace cadinspect {

// Reads an 8-bit grey or RGB image as 8-bit grey. With expected width/height > 0, a
// different size is an InputError(json_file, key, ...). Unreadable: InputError naming
// the image file.
cv::Mat ReadGreyImage(const std::filesystem::path& path, int expected_width = 0,
                      int expected_height = 0, const std::string& json_file = "",
                      const std::string& key = "");

// PNG (8 or 16 bit) or JPEG by extension, written atomically.
void WriteImage(const std::filesystem::path& path, const cv::Mat& image);

// NPY v1.0, little endian; CV_32F, CV_32S, CV_8U, CV_16U with 1 or 3 channels
// (shape H x W or H x W x C).
void WriteNpy(const std::filesystem::path& path, const cv::Mat& array);
cv::Mat ReadNpy(const std::filesystem::path& path);

// Visualisations: depth as 16-bit PNG scaled to the visible range, part ids as a
// deterministic colour per id (background black).
cv::Mat DepthToVisual16(const cv::Mat& depth);
cv::Mat PartIdToColour(const cv::Mat& part_id);
// Grey 0..1 float to 8-bit.
cv::Mat GreyToByte(const cv::Mat& grey);

}  // namespace cadinspect
