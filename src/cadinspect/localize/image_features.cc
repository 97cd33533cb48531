#include "cadinspect/localize/image_features.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "cadinspect/util/check.h"

namespace cadinspect {

cv::Mat ToGrey8(const cv::Mat& image) {
  CADINSPECT_CHECK(image.channels() == 1) << "grey images only";
  if (image.type() == CV_8U) return image;
  CADINSPECT_CHECK(image.depth() == CV_32F || image.depth() == CV_64F) << "CV_8U or float images";
  cv::Mat grey;
  image.convertTo(grey, CV_8U, 255.0);  // saturating
  return grey;
}

cv::Mat SmoothedFloat(const cv::Mat& grey, double sigma) {
  CADINSPECT_CHECK(grey.channels() == 1) << "grey images only";
  cv::Mat out;
  grey.convertTo(out, CV_32F, grey.depth() == CV_8U ? 1.0 / 255.0 : 1.0);
  if (sigma > 0) cv::GaussianBlur(out, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  return out;
}

ImageFeatures OrderedFeatures(const std::vector<cv::KeyPoint>& keypoints, const cv::Mat& descriptors, int max_features) {
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const cv::KeyPoint& ka = keypoints[static_cast<std::size_t>(a)];
    const cv::KeyPoint& kb = keypoints[static_cast<std::size_t>(b)];
    if (ka.response != kb.response) return ka.response > kb.response;
    if (ka.pt.y != kb.pt.y) return ka.pt.y < kb.pt.y;
    if (ka.pt.x != kb.pt.x) return ka.pt.x < kb.pt.x;
    if (ka.size != kb.size) return ka.size < kb.size;
    return ka.angle < kb.angle;
  });
  if (max_features > 0 && static_cast<int>(order.size()) > max_features) order.resize(static_cast<std::size_t>(max_features));
  ImageFeatures features;
  features.keypoints.reserve(order.size());
  if (order.empty()) return features;
  features.descriptors.create(static_cast<int>(order.size()), descriptors.cols, descriptors.type());
  for (std::size_t i = 0; i < order.size(); ++i) {
    features.keypoints.push_back(keypoints[static_cast<std::size_t>(order[i])]);
    descriptors.row(order[i]).copyTo(features.descriptors.row(static_cast<int>(i)));
  }
  return features;
}

namespace {

// Binary descriptors as rows of 64-bit words (zero padded).
std::vector<std::uint64_t> PackedRows(const cv::Mat& descriptors, int words) {
  std::vector<std::uint64_t> packed(static_cast<std::size_t>(descriptors.rows) * static_cast<std::size_t>(words), 0);
  for (int r = 0; r < descriptors.rows; ++r)
    std::memcpy(packed.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(words), descriptors.ptr<std::uint8_t>(r),
                static_cast<std::size_t>(descriptors.cols));
  return packed;
}

struct Nearest {
  int best = std::numeric_limits<int>::max(), second = std::numeric_limits<int>::max();
  int index = -1;
};

// Rows [begin, end) of a against every row of b: each row's two nearest, and, when
// `column` is given, each column's nearest row among these. Compiled twice, with and
// without the POPCNT instruction (the CPU picks at load time): a popcount per word is
// most of the work.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("popcnt", "default")))
#endif
void ScanRows(const std::uint64_t* pa, const std::uint64_t* pb, int words, int begin, int end, int nb, Nearest* rows,
              Nearest* column) {
  for (int i = begin; i < end; ++i) {
    const std::uint64_t* x = pa + static_cast<std::size_t>(i) * static_cast<std::size_t>(words);
    Nearest& row = rows[i];
    for (int j = 0; j < nb; ++j) {
      const std::uint64_t* y = pb + static_cast<std::size_t>(j) * static_cast<std::size_t>(words);
      int d = 0;
      for (int w = 0; w < words; ++w) d += __builtin_popcountll(x[w] ^ y[w]);
      if (d < row.best) {
        row.second = row.best;
        row.best = d;
        row.index = j;
      } else if (d < row.second) {
        row.second = d;
      }
      if (column && d < column[j].best) {
        column[j].best = d;
        column[j].index = i;
      }
    }
  }
}

// Brute-force Hamming matching in one pass over the distance matrix: each row of a's
// best and second-best distance in b, and each column of b's best row in a; ties go to
// the lower index, as cv::BFMatcher gives them. Rows are split over threads, the column
// minima reduced in a fixed order, so the result does not depend on the thread count.
std::vector<std::pair<int, int>> HammingRatioMatches(const cv::Mat& a, const cv::Mat& b, double ratio, bool mutual) {
  const int words = (a.cols + 7) / 8;
  const std::vector<std::uint64_t> pa = PackedRows(a, words), pb = PackedRows(b, words);
  const int na = a.rows, nb = b.rows;
  std::vector<Nearest> rows(static_cast<std::size_t>(na));
  constexpr int kChunk = 256;
  const int chunks = (na + kChunk - 1) / kChunk;
  std::vector<std::vector<Nearest>> columns(static_cast<std::size_t>(chunks), std::vector<Nearest>(mutual ? nb : 0));
  cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& range) {
    for (int c = range.start; c < range.end; ++c)
      ScanRows(pa.data(), pb.data(), words, c * kChunk, std::min(na, (c + 1) * kChunk), nb, rows.data(),
               mutual ? columns[static_cast<std::size_t>(c)].data() : nullptr);
  });
  std::vector<int> back(static_cast<std::size_t>(nb), -1);
  if (mutual)
    for (int j = 0; j < nb; ++j) {
      int best = std::numeric_limits<int>::max();
      for (const std::vector<Nearest>& column : columns)  // chunks in row order: the lower row wins ties
        if (column[static_cast<std::size_t>(j)].best < best) {
          best = column[static_cast<std::size_t>(j)].best;
          back[static_cast<std::size_t>(j)] = column[static_cast<std::size_t>(j)].index;
        }
    }
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < na; ++i) {
    const Nearest& row = rows[static_cast<std::size_t>(i)];
    if (row.index < 0 || !(row.best < ratio * row.second)) continue;
    if (mutual && back[static_cast<std::size_t>(row.index)] != i) continue;
    pairs.emplace_back(i, row.index);
  }
  return pairs;
}

}  // namespace

std::vector<std::pair<int, int>> RatioMatches(const ImageFeatures& a, const ImageFeatures& b, int norm, double ratio,
                                              bool mutual) {
  std::vector<std::pair<int, int>> pairs;
  if (a.keypoints.size() < 2 || b.keypoints.size() < 2) return pairs;
  if (norm == cv::NORM_HAMMING && a.descriptors.type() == CV_8U && b.descriptors.type() == CV_8U &&
      a.descriptors.cols == b.descriptors.cols)
    return HammingRatioMatches(a.descriptors, b.descriptors, ratio, mutual);
  cv::BFMatcher matcher(norm, false);
  std::vector<std::vector<cv::DMatch>> forward;
  matcher.knnMatch(a.descriptors, b.descriptors, forward, 2);
  std::vector<cv::DMatch> backward;
  if (mutual) matcher.match(b.descriptors, a.descriptors, backward);
  for (const auto& knn : forward) {
    if (knn.size() < 2) continue;
    const cv::DMatch& best = knn[0];
    if (!(best.distance < ratio * knn[1].distance)) continue;
    if (mutual && backward[static_cast<std::size_t>(best.trainIdx)].trainIdx != best.queryIdx) continue;
    pairs.emplace_back(best.queryIdx, best.trainIdx);
  }
  return pairs;
}

}  // namespace cadinspect
