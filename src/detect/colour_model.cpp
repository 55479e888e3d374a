#include "multicam_localization/detect/colour_model.hpp"

#include "multicam_localization/io/atomic_file.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mcl::detect {

namespace {

// Signed hue difference a - b on the 180-unit circle, in [-90, 90).
int hue_diff(int a, int b) { return ((a - b) % 180 + 270) % 180 - 90; }
int wrap_hue(int h) { return ((h % 180) + 180) % 180; }

bool in_class(const cv::Vec3b& hsv, const ColourClass& c) {
  const int h = hsv[0], s = hsv[1], v = hsv[2];
  const bool hue_ok = c.hue_min <= c.hue_max ? (h >= c.hue_min && h <= c.hue_max) : (h >= c.hue_min || h <= c.hue_max);
  return hue_ok && s >= c.sat_min && s <= c.sat_max && v >= c.val_min && v <= c.val_max;
}

double percentile(std::vector<int> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

cv::Mat to_hsv(const cv::Mat& bgr) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("colour model: expected a non-empty BGR8 image");
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  return hsv;
}

size_t count_in_class(const cv::Mat& hsv, const ColourClass& c) {
  size_t n = 0;
  for (int y = 0; y < hsv.rows; ++y) {
    const cv::Vec3b* row = hsv.ptr<cv::Vec3b>(y);
    for (int x = 0; x < hsv.cols; ++x) n += in_class(row[x], c);
  }
  return n;
}

// The ROI's pixels saturated and bright enough to carry a hue, with their circular hue histogram
// (each pixel spread over +-2 hue units with weights 1 2 3 2 1, so its peak is a smoothed one).
struct SaturatedPixels {
  std::vector<cv::Vec3b> pixels;
  std::vector<double> hue_histogram = std::vector<double>(180, 0.0);
};

SaturatedPixels saturated_pixels(const cv::Mat& hsv, const cv::Rect& roi, const LearnColourOptions& o) {
  SaturatedPixels out;
  for (int y = roi.y; y < roi.y + roi.height; ++y)
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const cv::Vec3b p = hsv.at<cv::Vec3b>(y, x);
      if (p[1] < o.min_saturation || p[2] < o.min_value) continue;
      out.pixels.push_back(p);
      for (int d = -2; d <= 2; ++d) out.hue_histogram[static_cast<size_t>(wrap_hue(p[0] + d))] += 3 - std::abs(d);
    }
  if (out.pixels.size() < 30)
    throw std::invalid_argument(
        "learn colour: the ROI holds no saturated colour (" + std::to_string(out.pixels.size()) +
        " pixels with saturation >= " + std::to_string(o.min_saturation) + "): draw it around the marker");
  return out;
}

// The saturated pixels within 20 hue units of the dominant hue: hue as an offset from it (dh),
// saturation (s) and value (v).
struct PeakSample {
  int peak = 0;
  std::vector<int> dh, s, v;
};

PeakSample sample_around_peak(const SaturatedPixels& sat) {
  PeakSample out;
  const auto& hist = sat.hue_histogram;
  out.peak = static_cast<int>(std::max_element(hist.begin(), hist.end()) - hist.begin());
  for (const auto& p : sat.pixels) {
    const int d = hue_diff(p[0], out.peak);
    if (std::abs(d) > 20) continue;
    out.dh.push_back(d);
    out.s.push_back(p[1]);
    out.v.push_back(p[2]);
  }
  return out;
}

// The class's hue range from offsets lo..hi around the peak hue.
void set_hue_range(ColourClass& c, int peak, int lo, int hi) {
  c.hue_min = wrap_hue(peak + lo);
  c.hue_max = wrap_hue(peak + hi);
}

// The fraction of the sample's pixels that the class accepts.
double sample_recall(const PeakSample& sample, const ColourClass& c) {
  size_t k = 0;
  for (size_t i = 0; i < sample.dh.size(); ++i)
    k += in_class(cv::Vec3b(static_cast<uchar>(wrap_hue(sample.peak + sample.dh[i])), static_cast<uchar>(sample.s[i]),
                            static_cast<uchar>(sample.v[i])),
                  c);
  return sample.dh.empty() ? 0.0 : static_cast<double>(k) / sample.dh.size();
}

size_t negative_count(const std::vector<cv::Mat>& negatives_hsv, const ColourClass& c) {
  size_t k = 0;
  for (const auto& n : negatives_hsv) k += count_in_class(n, c);
  return k;
}

// Tightens c (saturation floor up to the sample's 25th percentile, hue margins lo..hi in) while
// too many negative pixels pass and the sample keeps >= 90 % of its pixels. Returns how many
// negative pixels the final class passes.
size_t tighten_against_negatives(const PeakSample& sample, const std::vector<cv::Mat>& negatives_hsv,
                                 size_t negatives_total, const LearnColourOptions& o, int lo, int hi, ColourClass& c) {
  size_t neg = negative_count(negatives_hsv, c);
  const int sat_cap = static_cast<int>(percentile(sample.s, 0.25));
  for (int step = 0;
       negatives_total > 0 && static_cast<double>(neg) / negatives_total > o.max_negative_fraction && step < 40;
       ++step) {
    ColourClass before = c;
    if (step % 2 == 0 && c.sat_min + 5 <= sat_cap)
      c.sat_min += 5;
    else if (hi - lo > 6) {
      ++lo, --hi;
      set_hue_range(c, sample.peak, lo, hi);
    }
    if (sample_recall(sample, c) < 0.9) {
      c = before;
      break;
    }
    neg = negative_count(negatives_hsv, c);
  }
  return neg;
}

}  // namespace

LearnedColour learn_colour_class(const cv::Mat& bgr, const cv::Rect& roi, const std::vector<cv::Mat>& negatives,
                                 const std::string& class_name, int label, const LearnColourOptions& o) {
  const cv::Mat hsv = to_hsv(bgr);
  if (roi.area() <= 0 || (roi & cv::Rect(0, 0, bgr.cols, bgr.rows)) != roi)
    throw std::invalid_argument("learn colour: the ROI must lie inside the " + std::to_string(bgr.cols) + "x" +
                                std::to_string(bgr.rows) + " image");
  const PeakSample sample = sample_around_peak(saturated_pixels(hsv, roi, o));
  LearnedColour out;
  out.sample_pixels = sample.dh.size();
  ColourClass& c = out.colour;
  c.class_name = class_name;
  c.label = label;
  const int lo = static_cast<int>(percentile(sample.dh, 0.02)) - o.hue_margin,
            hi = static_cast<int>(percentile(sample.dh, 0.98)) + o.hue_margin;
  c.sat_min = std::max(20, static_cast<int>(percentile(sample.s, 0.05) * o.sat_floor_factor));
  c.val_min = std::max(20, static_cast<int>(percentile(sample.v, 0.05) * o.value_floor_factor));
  set_hue_range(c, sample.peak, lo, hi);
  std::vector<cv::Mat> neg_hsv;
  size_t neg_total = 0;
  for (const auto& n : negatives) {
    neg_hsv.push_back(to_hsv(n));
    neg_total += n.total();
  }
  const size_t neg = tighten_against_negatives(sample, neg_hsv, neg_total, o, lo, hi, c);
  out.sample_recall = sample_recall(sample, c);
  out.negative_pixels = neg;
  out.negative_fraction = neg_total ? static_cast<double>(neg) / neg_total : 0.0;
  if (neg_total > 0 && out.negative_fraction > o.max_negative_fraction) {
    std::ostringstream w;
    w << "the negatives share the colour (" << neg << " pixels pass, " << 100.0 * out.negative_fraction
      << " %): the class alone cannot reject them; the triangulation and gating must";
    out.warning = w.str();
  }
  return out;
}

double colour_fraction(const cv::Mat& bgr, const ColourClass& colour, const cv::Rect& roi) {
  const cv::Mat hsv = to_hsv(roi.area() > 0 ? bgr(roi & cv::Rect(0, 0, bgr.cols, bgr.rows)) : bgr);
  return static_cast<double>(count_in_class(hsv, colour)) / static_cast<double>(hsv.total());
}

std::string colour_classes_yaml(const std::vector<ColourClass>& classes) {
  std::ostringstream y;
  y << "# Colour classes of blob_detector (OpenCV 8-bit HSV: hue 0..179, saturation and value 0..255;\n"
       "# hue_min > hue_max wraps through 0). Written by mcloc learn-colour / blob_detector ~learn_colour.\n"
       "classes:\n";
  for (const auto& c : classes) {
    y << "  - {label: " << c.label << ", class_name: " << c.class_name << ", hue_min: " << c.hue_min
      << ", hue_max: " << c.hue_max << ", sat_min: " << c.sat_min << ", sat_max: " << c.sat_max
      << ", val_min: " << c.val_min << ", val_max: " << c.val_max;
    if (c.circularity_min >= 0) y << ", circularity_min: " << c.circularity_min;
    if (c.min_area_px2 >= 0) y << ", min_area_px2: " << c.min_area_px2;
    y << "}\n";
  }
  return y.str();
}

void write_colour_classes_file(const std::string& path, const std::vector<ColourClass>& classes) {
  io::write_file_atomically(path, colour_classes_yaml(classes));
}

// ---------------------------------------------------------------------------------- tracker
ColourTracker::ColourTracker(ColourClass learned, ColourTrackerParams params)
    : learned_(std::move(learned)), current_(learned_), params_(params) {
  const auto& p = params_;
  if (!(p.rate > 0 && p.rate <= 1) || p.max_hue_shift < 0 || !(p.min_floor_factor > 0 && p.min_floor_factor <= 1) ||
      !(p.min_sat_factor > 0 && p.min_sat_factor <= 1) || !(p.max_floor_factor >= 1) ||
      !(p.widen_factor > 0 && p.widen_factor < 1) || p.misses_before_widening < 0 ||
      !(p.value_margin > 0 && p.value_margin <= 1) || !(p.sat_margin > 0 && p.sat_margin <= 1))
    throw std::invalid_argument(
        "colour tracker: need rate in (0, 1], max_hue_shift >= 0, min_floor_factor and min_sat_factor in (0, 1], "
        "max_floor_factor >= 1, "
        "widen_factor in (0, 1), misses_before_widening >= 0, value_margin and sat_margin in (0, 1]");
  val_min_ = learned_.val_min;
  sat_min_ = learned_.sat_min;
}

int ColourTracker::hue_centre() const {
  const int width = wrap_hue(current_.hue_max - current_.hue_min);
  return wrap_hue(current_.hue_min + width / 2);
}

void ColourTracker::accepted(const std::vector<cv::Vec3b>& blob_pixels) {
  misses_ = 0;
  if (blob_pixels.size() < 5) return;
  cv::Mat bgr(1, static_cast<int>(blob_pixels.size()), CV_8UC3, const_cast<cv::Vec3b*>(blob_pixels.data()));
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  const int learned_width = wrap_hue(learned_.hue_max - learned_.hue_min);
  const int learned_centre = wrap_hue(learned_.hue_min + learned_width / 2);
  std::vector<int> dh, s, v;
  for (int i = 0; i < hsv.cols; ++i) {
    const cv::Vec3b p = hsv.at<cv::Vec3b>(0, i);
    dh.push_back(hue_diff(p[0], learned_centre));
    s.push_back(p[1]);
    v.push_back(p[2]);
  }
  const double r = params_.rate;
  hue_offset_ += r * (percentile(dh, 0.5) - hue_offset_);
  val_min_ += r * (percentile(v, 0.05) * params_.value_margin - val_min_);
  sat_min_ += r * (percentile(s, 0.05) * params_.sat_margin - sat_min_);
  clamp_to_limits();
}

void ColourTracker::missed() {
  if (++misses_ <= params_.misses_before_widening) return;
  val_min_ *= params_.widen_factor;
  clamp_to_limits();
}

void ColourTracker::clamp_to_limits() {
  const double shift = params_.max_hue_shift;
  hue_offset_ = std::clamp(hue_offset_, -shift, shift);
  val_min_ =
      std::clamp(val_min_, learned_.val_min * params_.min_floor_factor, learned_.val_min * params_.max_floor_factor);
  sat_min_ =
      std::clamp(sat_min_, learned_.sat_min * params_.min_sat_factor, learned_.sat_min * params_.max_floor_factor);
  const int off = static_cast<int>(std::lround(hue_offset_));
  current_.hue_min = wrap_hue(learned_.hue_min + off);
  current_.hue_max = wrap_hue(learned_.hue_max + off);
  current_.val_min = static_cast<int>(std::lround(val_min_));
  current_.sat_min = static_cast<int>(std::lround(sat_min_));
}

std::vector<cv::Vec3b> blob_pixels(const cv::Mat& bgr, const ColourClass& colour, const cv::Point& pixel,
                                   int radius_px) {
  const cv::Rect frame(0, 0, bgr.cols, bgr.rows);
  const cv::Rect box = cv::Rect(pixel.x - radius_px, pixel.y - radius_px, 2 * radius_px + 1, 2 * radius_px + 1) & frame;
  std::vector<cv::Vec3b> out;
  if (box.area() <= 0) return out;
  const cv::Mat hsv = to_hsv(bgr(box));
  cv::Mat mask(hsv.size(), CV_8U);
  for (int y = 0; y < hsv.rows; ++y)
    for (int x = 0; x < hsv.cols; ++x) mask.at<uint8_t>(y, x) = in_class(hsv.at<cv::Vec3b>(y, x), colour) ? 255 : 0;
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  if (n <= 1) return out;
  // The component at the pixel, else the one nearest to it.
  const cv::Point local = pixel - box.tl();
  int best = 0;
  double best_d = 1e18;
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x) {
      const int l = labels.at<int>(y, x);
      if (!l) continue;
      const double d = std::hypot(x - local.x, y - local.y);
      if (d < best_d) best_d = d, best = l;
    }
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x)
      if (labels.at<int>(y, x) == best) out.push_back(bgr.at<cv::Vec3b>(box.y + y, box.x + x));
  return out;
}

}  // namespace mcl::detect
