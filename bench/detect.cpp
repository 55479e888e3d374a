// Detector timings per 1280x720 frame, each against a peer measured in the same run:
//   blob detector: full resolution vs half resolution (cv::resize) vs half from a 1/2 JPEG decode,
//     and the edge refinement's cost (vs mask centroids);
//   checkerboard: frames without a board, ours (FAST_CHECK on a 640-wide copy) vs plain
//     cv::findChessboardCorners at full resolution without FAST_CHECK (what a naive node does);
//     and a frame with a board; and the sim's floor board seen from a lab camera (the fast check
//     passes, the quad search cannot assemble it, the sector-based fallback at full size finds it)
//     vs OpenCV's findChessboardCornersSB called directly on the same frame;
//   AprilTags: our wrapper vs libapriltag called directly on the same grey image (overhead).
// Plain main() printing a table; medians of interleaved repetitions, in CPU time of the calling
// thread (every detector here runs single-threaded), so other jobs on the machine do not skew
// the ratios; wall time is printed too.
#include "../test/detect/render.hpp"
#include "../test/detect/small_tags.hpp"
#include "multicam_localization/detect/apriltag_detector.hpp"
#include "multicam_localization/detect/blob_detector.hpp"
#include "multicam_localization/detect/checkerboard_detector.hpp"
#include "multicam_localization/ingest/jpeg_codec.hpp"
#include "multicam_localization/sim/lab.hpp"

#include "bench_common.hpp"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <functional>
#include <random>
#include <vector>

namespace {

namespace render = mcl::detect::test;
using bench::race;

cv::Mat lab_like_frame() {
  // A textured floor with 6 orange reference discs and a green head, 1280x720.
  cv::Mat img(720, 1280, CV_8UC3);
  cv::randu(img, 90, 150);
  cv::GaussianBlur(img, img, cv::Size(9, 9), 3);
  const double pts[6][2] = {{200, 150}, {640, 120}, {1080, 160}, {180, 600}, {660, 620}, {1100, 590}};
  for (const auto& p : pts) render::paint_disc(img, p[0] + 0.3, p[1] + 0.6, 9, cv::Vec3b(0, 110, 255));
  render::paint_disc(img, 700.4, 380.2, 14, cv::Vec3b(40, 200, 40));
  return img;
}

}  // namespace

int main() {
  const std::string opencv_data = "/usr/share/doc/opencv-doc/examples/data";
  const std::string visp = "/usr/share/visp-images-data/ViSP-images/AprilTag";
  std::printf("%-62s %10s %10s %8s\n", "case (1280x720), median CPU ms per frame", "ours ms", "peer ms", "ratio");

  // ---------------------------------------------------------------- blobs
  {
    mcl::detect::BlobDetectorParams p;
    // The classes of config/blob_classes.yaml.
    p.classes = {{0, "orange", 3, 20, 180, 255, 180, 255, 0.4, 40}, {1, "head", 45, 75, 100, 255, 40, 255}};
    const mcl::detect::BlobDetector full(p);
    auto mask_params = p;
    mask_params.edge_refinement = false;
    const mcl::detect::BlobDetector mask_only(mask_params);
    p.half_resolution = true;
    const mcl::detect::BlobDetector half(p);
    const cv::Mat img = lab_like_frame();
    mcl::ingest::JpegEncoder enc;
    mcl::ingest::JpegDecoder dec;
    const auto jpeg = enc.encode(img, 10);
    mcl::ingest::DecodeOptions full_opt, half_opt;
    half_opt.scale_denominator = 2;
    size_t n_full = 0, n_half = 0;
    const auto t =
        race({[&] { n_full = full.detect(img).observations.size(); },
              [&] { n_half = half.detect(img).observations.size(); }, [&] { full.detect(dec.decode(jpeg, full_opt)); },
              [&] { half.detect_reduced(dec.decode(jpeg, half_opt), 2, img.size()); }, [&] { mask_only.detect(img); }},
             30);
    std::printf("%-62s %10.2f %10.2f %8.2f\n", "blobs: full res with edge refinement vs mask centroids", t[0], t[4],
                t[0] / t[4]);
    std::printf("%-62s %10.2f %10.2f %8.2f\n", "blobs: half res (resize) vs full res", t[1], t[0], t[1] / t[0]);
    std::printf("%-62s %10.2f %10.2f %8.2f\n", "blobs: JPEG q10 1/2 decode + detect vs full decode + detect", t[3],
                t[2], t[3] / t[2]);
    std::printf("  (blobs found: full %zu, half %zu, of 7)\n", n_full, n_half);
  }

  // ---------------------------------------------------------------- checkerboard
  {
    const mcl::detect::CheckerboardDetector ours{mcl::detect::CheckerboardParams{}};
    cv::Mat no_board = cv::imread(opencv_data + "/aloeL.jpg", cv::IMREAD_GRAYSCALE);
    cv::resize(no_board, no_board, cv::Size(1280, 720));
    cv::Mat board = cv::imread(opencv_data + "/left01.jpg", cv::IMREAD_GRAYSCALE);
    cv::resize(board, board, cv::Size(1280, 720), 0, 0, cv::INTER_CUBIC);
    std::vector<cv::Point2f> corners;
    bool peer_found = true;
    const auto t = race({[&] { ours.detect(no_board); },
                         [&] {
                           peer_found =
                               cv::findChessboardCorners(no_board, cv::Size(9, 6), corners,
                                                         cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
                         }},
                        5);
    std::printf("%-62s %10.2f %10.2f %8.3f\n", "checkerboard: no-board frame vs full-res no FAST_CHECK", t[0], t[1],
                t[0] / t[1]);
    size_t found = 0;
    const auto tb =
        race({[&] { found = ours.detect(board).observations.size(); },
              [&] {
                cv::findChessboardCorners(board, cv::Size(9, 6), corners,
                                          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
                cv::Mat g = board;
                cv::cornerSubPix(g, corners, cv::Size(11, 11), cv::Size(-1, -1),
                                 cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
              }},
             5);
    std::printf("%-62s %10.2f %10.2f %8.3f\n", "checkerboard: board frame (left01 upscaled) vs full-res + subpix",
                tb[0], tb[1], tb[0] / tb[1]);
    std::printf("  (board corners found: %zu of 54; peer false positive on no-board frame: %s)\n", found,
                peer_found ? "yes" : "no");
  }

  // ---------------------------------------------------------------- checkerboard, sb_fallback
  {
    const mcl::sim::Lab lab(mcl::sim::LabParams::default_lab(), 5);
    cv::setNumThreads(1);  // after the (parallel) pre-render: thread CPU time is then all the work
    mcl::ingest::JpegDecoder dec;
    const auto jpeg = lab.render_jpeg(0, 0.0);
    mcl::ingest::DecodeOptions grey_decode;
    grey_decode.format = mcl::ingest::PixelFormat::kMono8;
    const cv::Mat grey = dec.decode(jpeg, grey_decode);
    const mcl::detect::CheckerboardParams with_params;
    auto without_params = with_params;
    without_params.sb_fallback = false;
    const mcl::detect::CheckerboardDetector with_fallback(with_params), without_fallback(without_params);
    const cv::Size pattern(with_params.cols, with_params.rows);
    size_t found = 0, found_without = 0;
    bool peer_found = false;
    std::vector<cv::Point2f> corners;
    const auto t = race({[&] { found = with_fallback.detect(grey).observations.size(); },
                         [&] {
                           peer_found = cv::findChessboardCornersSB(
                               grey, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE);
                         },
                         [&] { found_without = without_fallback.detect(grey).observations.size(); }},
                        3);
    std::printf("%-62s %10.2f %10.2f %8.3f\n", "checkerboard: sim floor board, sb_fallback vs SB alone", t[0], t[1],
                t[0] / t[1]);
    std::printf("%-62s %10.2f\n", "checkerboard: same frame, no sb_fallback (not found)", t[2]);
    std::printf("  (sim cam1 board corners: %zu with the fallback, %zu without; SB alone found it: %s)\n", found,
                found_without, peer_found ? "yes" : "no");
    cv::setNumThreads(-1);
  }

  // ---------------------------------------------------------------- AprilTags
  {
    cv::Mat tags = cv::imread(visp + "/benchmark/1920x1080/tag36_11_1920x1080.png", cv::IMREAD_GRAYSCALE);
    cv::resize(tags, tags, cv::Size(1280, 720), 0, 0, cv::INTER_AREA);
    mcl::detect::AprilTagParams p;  // decimate 2, 1 thread, refine_edges, sharpening 0.25, 2 bits
    p.small_tag_pass = false;       // the wrapper's own cost; the second pass is measured below
    const mcl::detect::AprilTagDetector ours(p);
    apriltag_family_t* family = tag36h11_create();
    apriltag_detector_t* td = apriltag_detector_create();
    apriltag_detector_add_family_bits(td, family, p.max_bits_corrected);
    td->quad_decimate = static_cast<float>(p.decimate);
    td->quad_sigma = static_cast<float>(p.blur_sigma);
    td->nthreads = p.threads;
    td->refine_edges = p.refine_edges;
    td->decode_sharpening = p.decode_sharpening;
    int n_direct = 0;
    size_t n_ours = 0;
    const auto t = race({[&] { n_ours = ours.detect(tags).observations.size(); },
                         [&] {
                           image_u8_t im{tags.cols, tags.rows, static_cast<int32_t>(tags.step[0]), tags.data};
                           zarray_t* d = apriltag_detector_detect(td, &im);
                           n_direct = zarray_size(d);
                           apriltag_detections_destroy(d);
                         }},
                        40);
    std::printf("%-62s %10.2f %10.2f %8.3f\n", "apriltag: our wrapper vs libapriltag direct (overhead)", t[0], t[1],
                t[0] / t[1]);
    std::printf("  (tags: ours %zu, direct %d)\n", n_ours, n_direct);
    apriltag_detector_destroy(td);
    tag36h11_destroy(family);
  }

  // ---------------------------------------------------------------- small AprilTags
  // Recall and CPU of the default detector (decimate 2 + full-resolution second pass around small
  // dark squares) against plain decimate 2 and plain decimate 1, in the same run.
  {
    struct Scene {
      std::string name;
      cv::Mat grey;
      size_t tags;
    };
    std::vector<Scene> scenes;
    for (auto [lo, hi] : {std::pair{12.0, 20.0}, {18.0, 30.0}, {25.0, 30.0}}) {
      const auto s = render::render_small_tags(lo, hi, 11);
      char name[64];
      std::snprintf(name, sizeof name, "rendered %.0f-%.0f px x45", lo, hi);
      scenes.push_back({name, s.grey, s.tags.size()});
    }
    const cv::Mat photo = cv::imread(visp + "/AprilTag.pgm", cv::IMREAD_GRAYSCALE);
    for (double scale : {0.5, 0.4}) {
      cv::Mat small;
      cv::resize(photo, small, cv::Size(), scale, scale, cv::INTER_AREA);
      char name[64];
      std::snprintf(name, sizeof name, "AprilTag.pgm x%.1f (%dx%d)", scale, small.cols, small.rows);
      scenes.push_back({name, small, 12});
    }
    cv::Mat big = cv::imread(visp + "/benchmark/1920x1080/tag36_11_1920x1080.png", cv::IMREAD_GRAYSCALE);
    cv::resize(big, big, cv::Size(1280, 720), 0, 0, cv::INTER_AREA);
    scenes.push_back({"tag36_11 benchmark 1280x720 (large tags)", big, 0});
    mcl::detect::AprilTagParams plain2;
    plain2.small_tag_pass = false;
    auto plain1 = plain2;
    plain1.decimate = 1.0;
    const mcl::detect::AprilTagDetector d2(plain2), d1(plain1), two({});
    std::printf("\nsmall tags: tags found and median CPU ms per frame (one thread)\n");
    std::printf("%-42s %6s %12s %12s %12s %9s %9s\n", "scene", "tags", "decimate 2", "decimate 1", "two-pass",
                "vs dec 2", "vs dec 1");
    for (const auto& sc : scenes) {
      size_t n2 = 0, n1 = 0, nt = 0;
      const auto t = race(
          {[&] { n2 = d2.detect(sc.grey).observations.size(); }, [&] { n1 = d1.detect(sc.grey).observations.size(); },
           [&] { nt = two.detect(sc.grey).observations.size(); }},
          9);
      char c2[32], c1[32], ct[32], truth[16];
      std::snprintf(c2, sizeof c2, "%zu/%.1f", n2, t[0]);
      std::snprintf(c1, sizeof c1, "%zu/%.1f", n1, t[1]);
      std::snprintf(ct, sizeof ct, "%zu/%.1f", nt, t[2]);
      if (sc.tags)
        std::snprintf(truth, sizeof truth, "%zu", sc.tags);
      else
        std::snprintf(truth, sizeof truth, "-");
      std::printf("%-42s %6s %12s %12s %12s %9.2f %9.2f\n", sc.name.c_str(), truth, c2, c1, ct, t[2] / t[0],
                  t[2] / t[1]);
    }
    std::printf("  (cells: tags found / ms; ratios: two-pass CPU over plain decimate 2 and over decimate 1)\n");
  }
  return 0;
}
