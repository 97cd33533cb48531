// report.html of an assembly inspection (issue 3, paper 000's automatically generated
// report): one self-contained page, with no external resources (images are embedded as
// base64 PNG data URIs), so it can be mailed, archived or opened offline.
//
// The page holds a title (the assembly's name and the time given in ReportOptions, so
// the same run gives the same page), a summary line, a table of elements with one
// `<tr class="element">` per inspected element, the non-conforming ones first (nok,
// then uninspectable, then ok; assembly order within each) with, under the a contrario
// rule, the reason and the measured offset; then a close-up per view of each
// non-conforming element (its nominal outline, and its outline at the measured pose in
// blue); and per view the image with every element's edgelets drawn (matched or
// supported green, considered but unmatched red, not considered grey) and the view's
// pose-refinement figures. All text is HTML-escaped.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <string_view>

#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/io/dataset.h"

namespace cadinspect {

struct ReportOptions {
  std::string timestamp;         // date and time shown in the title (the caller's clock); empty: none
  int max_image_width_px = 960;  // views wider than this are downscaled to it (0: full size)
  int edgelet_radius_px = 1;     // radius of the drawn edgelet dots, in report pixels
  bool images = true;            // embed the view images (false: table and figures only)
  int closeup_px = 240;          // longest side of a non-conforming element's close-up per view

  void Check() const;
};

// The whole page. Reads the views' images from the dataset. InputError for an image
// that cannot be read.
std::string AssemblyReportHtml(const AssemblyInspectionResult& result, const Dataset& dataset,
                               const AssemblyInspectionOptions& options, const ReportOptions& report = {});

// Writes AssemblyReportHtml atomically to path. RuntimeError naming the file on failure.
void WriteAssemblyReport(const std::filesystem::path& path, const AssemblyInspectionResult& result,
                         const Dataset& dataset, const AssemblyInspectionOptions& options,
                         const ReportOptions& report = {});

// The page's style sheet (without <style>), for the pages that show elements the same
// way (the hand-held mode's report).
const char* AssemblyReportStyle();

// Helpers, public for tests.
std::string EscapeHtml(std::string_view text);  // & < > " ' as entities
std::string Fixed(double value, int digits);       // `digits` after the point, as printf's "%.*f" writes it
std::string Base64Encode(std::string_view bytes);  // RFC 4648, with '=' padding
std::string PngDataUri(const cv::Mat& image);      // "data:image/png;base64,..."; RuntimeError if it cannot encode

}  // namespace cadinspect
