#include "cadinspect/compare/gradient_evidence.h"

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/rounding.h"

namespace cadinspect {

void EvidenceOptions::Check() const {
  if (!(blur_sigma_px >= 0 && blur_sigma_px <= 10)) throw InputError("<options>", "evidence.blur_sigma_px", "expected 0..10");
  if (noise_tile_px < 8 || noise_tile_px > 1024) throw InputError("<options>", "evidence.noise_tile_px", "expected 8..1024");
  if (!(noise_quantile > 0 && noise_quantile < 1)) throw InputError("<options>", "evidence.noise_quantile", "expected 0 < q < 1");
  if (!(min_noise > 0)) throw InputError("<options>", "evidence.min_noise", "expected > 0");
  if (!(k_sigma > 0)) throw InputError("<options>", "evidence.k_sigma", "expected > 0");
  if (!(search_px >= 0 && search_px <= 50)) throw InputError("<options>", "evidence.search_px", "expected 0..50 px");
  if (!(orientation_tolerance_deg > 0 && orientation_tolerance_deg < 90))
    throw InputError("<options>", "evidence.orientation_tolerance_deg", "expected 0 < angle < 90");
  if (chance_shifts_px.empty() && chance_turns_deg.empty())
    throw InputError("<options>", "evidence.chance_shifts_px", "expected at least one displacement or turn");
  for (double s : chance_shifts_px)
    if (!(s > search_px)) throw InputError("<options>", "evidence.chance_shifts_px", "expected each > search_px");
  for (double t : chance_turns_deg)
    if (!(t > orientation_tolerance_deg && t < 180 - orientation_tolerance_deg))
      throw InputError("<options>", "evidence.chance_turns_deg", "expected each between the tolerance and 180 - it");
  if (!(dependence_px > 0)) throw InputError("<options>", "evidence.dependence_px", "expected > 0");
  if (!(min_chance > 0 && min_chance < 1)) throw InputError("<options>", "evidence.min_chance", "expected 0 < p < 1");
}

GradientEvidence ComputeGradientEvidence(const cv::Mat& grey, const EvidenceOptions& options) {
  options.Check();
  CADINSPECT_CHECK(grey.type() == CV_8UC1 && !grey.empty()) << "an 8-bit grey image";
  GradientEvidence out;
  const int width = grey.cols, height = grey.rows, tile = options.noise_tile_px;
  const int tiles_x = (width + tile - 1) / tile, tiles_y = (height + tile - 1) / tile;
  // Rayleigh: the q-quantile of the magnitude is sigma * sqrt(-2 ln(1 - q)).
  const double rayleigh = std::sqrt(-2.0 * std::log(1.0 - options.noise_quantile));
  // The tile quantile, exactly, without sorting a tile. The input is 8-bit and so is its
  // blur, so the Sobel components are integers and the squared magnitude is an integer
  // (below 2^22, exact in float): a histogram of it, clipped at kSquares, gives the
  // quantile's rank exactly, and the quantile is the square root of its bin (the same
  // float as cv::magnitude's). A tile whose quantile lies beyond the clip (gradient noise
  // of tens of grey levels) is selected the slow way.
  constexpr int kSquares = 1024;
  cv::Mat squares(height, width, CV_16U);
  out.gx.create(height, width, CV_32F);
  out.gy.create(height, width, CV_32F);
  out.magnitude.create(height, width, CV_32F);
  // Blur, gradient, magnitude and squares in bands of rows, each band from its own rows
  // and a halo (the blur's radius, then the Sobel's one row) cut from the image with
  // BORDER_ISOLATED: rows at the image's top and bottom get BORDER_REPLICATE as on the
  // whole image, and the halo rows, extrapolated wrongly, are dropped. The same numbers
  // as the whole-image calls (tested), one pass through the cache, and no OpenCV threads
  // inside (they scaled badly on two cores).
  // OpenCV's 8-bit Gaussian reaches round(3 sigma) rows; the Sobel one more.
  const int halo = static_cast<int>(std::ceil(3 * options.blur_sigma_px)) + 2;
  constexpr int kBand = 64;
  tbb::parallel_for(tbb::blocked_range<int>(0, (height + kBand - 1) / kBand, 1), [&](const tbb::blocked_range<int>& range) {
   cv::Mat smooth, gx, gy;
   for (int band = range.begin(); band != range.end(); ++band) {
    const int y0 = band * kBand, y1 = std::min(height, y0 + kBand);
    const int h0 = std::max(0, y0 - halo), h1 = std::min(height, y1 + halo);
    const cv::Mat rows = grey.rowRange(h0, h1);
    if (options.blur_sigma_px > 0)
      cv::GaussianBlur(rows, smooth, cv::Size(0, 0), options.blur_sigma_px, options.blur_sigma_px,
                       cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
    else
      smooth = rows;
    cv::Sobel(smooth, gx, CV_32F, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
    cv::Sobel(smooth, gy, CV_32F, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
    gx.rowRange(y0 - h0, y1 - h0).copyTo(out.gx.rowRange(y0, y1));
    gy.rowRange(y0 - h0, y1 - h0).copyTo(out.gy.rowRange(y0, y1));
    cv::Mat magnitude = out.magnitude.rowRange(y0, y1);
    cv::magnitude(out.gx.rowRange(y0, y1), out.gy.rowRange(y0, y1), magnitude);
    for (int y = y0; y < y1; ++y) {
      const float* px = out.gx.ptr<float>(y);
      const float* py = out.gy.ptr<float>(y);
      std::uint16_t* q = squares.ptr<std::uint16_t>(y);
      for (int x = 0; x < width; ++x)
        q[x] = static_cast<std::uint16_t>(std::min(px[x] * px[x] + py[x] * py[x], static_cast<float>(kSquares)));
    }
   }
  });
  cv::Mat tiles(tiles_y, tiles_x, CV_32F);
  tbb::parallel_for(tbb::blocked_range<int>(0, tiles_y * tiles_x, 16), [&](const tbb::blocked_range<int>& range) {
   constexpr int kWays = 4;  // interleaved histograms: runs of one value would serialise the counts
   std::vector<int> histograms(kWays * (kSquares + 1));
   std::vector<float> values;
   for (int t = range.begin(); t != range.end(); ++t) {
    const int ty = t / tiles_x, tx = t % tiles_x;
    const int x0 = tx * tile, y0 = ty * tile, x1 = std::min(width, x0 + tile), y1 = std::min(height, y0 + tile);
    std::fill(histograms.begin(), histograms.end(), 0);
    for (int y = y0; y < y1; ++y) {
      const std::uint16_t* q = squares.ptr<std::uint16_t>(y);
      int x = x0;
      for (; x + kWays <= x1; x += kWays)
        for (int j = 0; j < kWays; ++j) ++histograms[j * (kSquares + 1) + q[x + j]];
      for (; x < x1; ++x) ++histograms[q[x]];
    }
    const std::size_t count = static_cast<std::size_t>(x1 - x0) * static_cast<std::size_t>(y1 - y0);
    const std::size_t rank = static_cast<std::size_t>(options.noise_quantile * (count - 1));
    std::size_t below = 0;
    int bin = 0;
    for (; bin < kSquares; ++bin) {
      std::size_t in = 0;
      for (int j = 0; j < kWays; ++j) in += static_cast<std::size_t>(histograms[j * (kSquares + 1) + bin]);
      if (below + in > rank) break;
      below += in;
    }
    float quantile = std::sqrt(static_cast<float>(bin));
    if (bin == kSquares) {
      values.clear();
      for (int y = y0; y < y1; ++y) {
        const float* m = out.magnitude.ptr<float>(y);
        values.insert(values.end(), m + x0, m + x1);
      }
      const auto at = values.begin() + static_cast<std::ptrdiff_t>(rank);
      std::nth_element(values.begin(), at, values.end());
      quantile = *at;
    }
    tiles.at<float>(ty, tx) = static_cast<float>(std::max(options.min_noise, quantile / rayleigh));
   }
  });
  {
    std::vector<float> all(tiles.begin<float>(), tiles.end<float>());
    std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(all.size() / 2), all.end());
    out.median_noise = all[all.size() / 2];
  }
  // Bilinear between tile centres (cv::resize aligns the centres of the two grids).
  cv::resize(tiles, out.noise, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
  // Non-maximum suppression across the gradient, above k_sigma noise levels.
  out.edges = cv::Mat::zeros(height, width, CV_8U);
  const float k = static_cast<float>(options.k_sigma);
  const float tan22 = 0.41421356f, tan67 = 2.41421356f;
  // The neighbour pair across the gradient: left/right, up/down or one of the diagonals,
  // chosen per pixel; four pixels at a time with OpenCV's universal intrinsics (all
  // candidates loaded, the pair selected by masks), the same test as the scalar tail.
  tbb::parallel_for(tbb::blocked_range<int>(1, height - 1, 32), [&](const tbb::blocked_range<int>& range) {
   for (int y = range.begin(); y != range.end(); ++y) {
    const float* m = out.magnitude.ptr<float>(y);
    const float* mu = out.magnitude.ptr<float>(y - 1);
    const float* md = out.magnitude.ptr<float>(y + 1);
    const float* gx = out.gx.ptr<float>(y);
    const float* gy = out.gy.ptr<float>(y);
    const float* noise = out.noise.ptr<float>(y);
    std::uint8_t* e = out.edges.ptr<std::uint8_t>(y);
    int x = 1;
#if CV_SIMD128
    const cv::v_float32x4 v_tan22 = cv::v_setall_f32(tan22), v_tan67 = cv::v_setall_f32(tan67);
    const cv::v_float32x4 v_k = cv::v_setall_f32(k), zero = cv::v_setzero_f32();
    auto four = [&](int i) {
      const cv::v_float32x4 v = cv::v_load(m + i);
      const cv::v_float32x4 gxv = cv::v_load(gx + i), gyv = cv::v_load(gy + i);
      const cv::v_float32x4 ax = cv::v_abs(gxv), ay = cv::v_abs(gyv);
      const cv::v_float32x4 horizontal = ay <= v_tan22 * ax, vertical = ay >= v_tan67 * ax;
      const cv::v_float32x4 main_diagonal =
          cv::v_reinterpret_as_f32(cv::v_reinterpret_as_u32(gxv > zero) == cv::v_reinterpret_as_u32(gyv > zero));
      const cv::v_float32x4 a = cv::v_select(
          horizontal, cv::v_load(m + i - 1),
          cv::v_select(vertical, cv::v_load(mu + i), cv::v_select(main_diagonal, cv::v_load(mu + i - 1), cv::v_load(mu + i + 1))));
      const cv::v_float32x4 b = cv::v_select(
          horizontal, cv::v_load(m + i + 1),
          cv::v_select(vertical, cv::v_load(md + i), cv::v_select(main_diagonal, cv::v_load(md + i + 1), cv::v_load(md + i - 1))));
      return cv::v_reinterpret_as_u32((v > v_k * cv::v_load(noise + i)) & (v >= a) & (v > b));
    };
    for (; x + 16 <= width - 1; x += 16) cv::v_store(e + x, cv::v_pack_b(four(x), four(x + 4), four(x + 8), four(x + 12)));
#endif
    for (; x < width - 1; ++x) {
      const float v = m[x];
      if (v <= k * noise[x]) continue;
      const float ax = std::abs(gx[x]), ay = std::abs(gy[x]);
      float a, b;
      if (ay <= tan22 * ax) {  // horizontal gradient: compare left and right
        a = m[x - 1];
        b = m[x + 1];
      } else if (ay >= tan67 * ax) {  // vertical gradient
        a = mu[x];
        b = md[x];
      } else if ((gx[x] > 0) == (gy[x] > 0)) {  // along the main diagonal
        a = mu[x - 1];
        b = md[x + 1];
      } else {
        a = mu[x + 1];
        b = md[x - 1];
      }
      if (v >= a && v > b) e[x] = 255;
    }
   }
  });
  return out;
}

double SupportOffset(const GradientEvidence& evidence, const Eigen::Vector2d& pixel, const Eigen::Vector2d& normal,
                     double search_px, double cos_tolerance) {
  const int n = static_cast<int>(std::floor(search_px));
  const int width = evidence.width(), height = evidence.height();
  for (int step = 0; step <= 2 * n; ++step) {
    const int k = (step % 2 == 1) ? (step + 1) / 2 : -(step / 2);
    const Eigen::Vector2d q = pixel + k * normal;
    const int x = static_cast<int>(RoundHalfAway(q.x())), y = static_cast<int>(RoundHalfAway(q.y()));
    if (x < 0 || y < 0 || x >= width || y >= height || !evidence.IsEdge(x, y)) continue;
    const double gx = evidence.gx.at<float>(y, x), gy = evidence.gy.at<float>(y, x);
    const double g = evidence.magnitude.at<float>(y, x);
    if (g <= 0) continue;
    if (std::abs(gx * normal.x() + gy * normal.y()) / g >= cos_tolerance) return k;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

std::vector<EdgeletSupport> SupportOfEdgelets(const GradientEvidence& evidence,
                                              const std::vector<ProjectedEdgelet>& edgelets,
                                              const std::vector<std::uint8_t>& use, const EvidenceOptions& options) {
  CADINSPECT_CHECK(use.size() == edgelets.size()) << "one use flag per edgelet";
  const double cos_tolerance = std::cos(options.orientation_tolerance_deg * std::numbers::pi / 180.0);
  std::vector<EdgeletSupport> each(edgelets.size());
  std::vector<Eigen::Rotation2Dd> turns;
  for (double t : options.chance_turns_deg) turns.emplace_back(t * std::numbers::pi / 180.0);
  auto supported = [&](const Eigen::Vector2d& p, const Eigen::Vector2d& n) {
    return !std::isnan(SupportOffset(evidence, p, n, options.search_px, cos_tolerance));
  };
  for (std::size_t i = 0; i < edgelets.size(); ++i) {
    if (!use[i]) continue;
    const ProjectedEdgelet& e = edgelets[i];
    EdgeletSupport& s = each[i];
    s.tested = true;
    s.supported = supported(e.pixel, e.normal);
    for (double shift : options.chance_shifts_px)
      for (double sign : {-1.0, 1.0}) {
        const Eigen::Vector2d p = e.pixel + sign * shift * e.normal;
        if (p.x() < 0 || p.y() < 0 || p.x() > evidence.width() - 1 || p.y() > evidence.height() - 1) continue;
        ++s.chance_tested;
        s.chance_supported += supported(p, e.normal);
      }
    for (const auto& turn : turns) {
      ++s.chance_tested;
      s.chance_supported += supported(e.pixel, turn * e.normal);
    }
  }
  return each;
}

SupportCount PoolSupport(const std::vector<EdgeletSupport>& each, const std::vector<std::uint8_t>& use,
                         const EvidenceOptions& options) {
  CADINSPECT_CHECK(use.size() == each.size()) << "one use flag per edgelet";
  SupportCount count;
  for (std::size_t i = 0; i < each.size(); ++i) {
    if (!use[i]) continue;
    CADINSPECT_CHECK(each[i].tested) << "edgelet " << i << " pooled but not tested";
    ++count.tested;
    count.supported += each[i].supported;
    count.chance_tested += each[i].chance_tested;
    count.chance_supported += each[i].chance_supported;
  }
  // Laplace's rule keeps a chance level of 0 out of a region where nothing was seen.
  count.chance = std::max(options.min_chance, (count.chance_supported + 1.0) / (count.chance_tested + 2.0));
  return count;
}

SupportCount CountSupport(const GradientEvidence& evidence, const std::vector<ProjectedEdgelet>& edgelets,
                          const std::vector<std::uint8_t>& use, const EvidenceOptions& options,
                          std::vector<std::uint8_t>* supported_out) {
  const std::vector<EdgeletSupport> each = SupportOfEdgelets(evidence, edgelets, use, options);
  if (supported_out) {
    supported_out->assign(edgelets.size(), 0);
    for (std::size_t i = 0; i < each.size(); ++i) (*supported_out)[i] = each[i].supported;
  }
  return PoolSupport(each, use, options);
}

double ShareBeyondChance(int tested, int supported, double chance) {
  if (tested <= 0) return 0;
  return std::clamp((static_cast<double>(supported) / tested - chance) / (1 - chance), 0.0, 1.0);
}

double Log10BinomialTail(int n, int k, double p) {
  if (k <= 0) return 0.0;
  if (k > n) return -std::numeric_limits<double>::infinity();
  p = std::clamp(p, 1e-12, 1 - 1e-12);
  const double lp = std::log(p), lq = std::log1p(-p);
  auto log_term = [&](int i) {
    return std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) + i * lp + (n - i) * lq;
  };
  // Sum from k upwards in log space; the terms fall geometrically past the mode.
  const double first = log_term(k);
  double sum = 1.0;  // relative to exp(first)
  for (int i = k + 1; i <= n; ++i) {
    const double r = std::exp(log_term(i) - first);
    sum += r;
    if (i > n * p && r < 1e-14 * sum) break;
  }
  return std::min(0.0, (first + std::log(sum)) / std::log(10.0));
}

double UnitsPerEdgelet(double spacing_px, const EvidenceOptions& options) {
  return std::min(1.0, std::max(spacing_px, 1.0) / options.dependence_px);
}

double Log10Nfa(double tested, double supported, double chance, double units_per_edgelet, double tests) {
  const int n = static_cast<int>(std::lround(tested * units_per_edgelet));
  const int k = static_cast<int>(std::lround(supported * units_per_edgelet));
  return std::log10(std::max(1.0, tests)) + Log10BinomialTail(n, k, chance);
}

}  // namespace cadinspect
