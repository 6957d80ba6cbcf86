// The deterministic cost model of projection shadows (shadows/projection_shadows.h):
// predicted milliseconds of a frame's plan from counts, so that the `heuristic`
// scheduler decides without reading a clock (docs/contributing.md).
//
// The coefficients below were fitted by least squares to the stage times that the
// frame pipeline measured for the vague, correct and detailed tiers on synthetic
// scenes (2 to 10 boxes, 4 spheres of 16 to 192 segments, over a receiver plane;
// 320x240 to 1280x720; 2 threads on the project's 2-core machine), by
//
//   ./build/bench/bench_projection --benchmark_min_time=0.3
//
// which prints this block (bench/README.md has the run, the fit and its residuals).
// The block below is from the run of 2026-12-15 (load average 5-9 on the 2 cores
// from other users of the machine; the fit uses each stage's least disturbed
// iteration).
// Other machines or thread counts need their own run: the model predicts the
// calibration machine's times, and the budget is in those milliseconds. The run was
// made at the camera tile of 32, the default then; the passes are drawn with the
// camera pass's tile, whose default is 128 since 2026-12-23 (not refitted since).
#pragma once

namespace penumbra {

/// Counts a frame's plan is made of; the cost model is linear in them.
struct CostFeatures {
  double lights = 0;              // visibility passes: one per light
  double shadowPixels = 0;        // their pixels: lights x width x height
  double shadows = 0;             // shadow entities built (each: one projection, one hull, a report)
  double projectedVertices = 0;   // occluder vertices projected: the centre projection + K per detailed shadow
  double passes = 0;              // polygon passes drawn
  double passPixels = 0;          // pixels of their windows (scissors, or the image)
  double passTriangles = 0;       // triangles drawn
  double accumulatedPixels = 0;   // K x pixels accumulated (the accumulation's scissor, or the image)
};

/// Predicted wall time in ms of each stage of a frame, as the pipeline times them:
///   build  (beginFrame, `map_build`) = build0 + perShadow shadows + perVertex projectedVertices
///   raster (`light_raster`)          = perPass passes + perPassPixel passPixels + perTriangle passTriangles
///   shadow (`shadow`)                = perLight lights + perPixel shadowPixels + perAccumulated accumulatedPixels
struct CostModel {
  double build0 = 0, perShadow = 0, perVertex = 0;
  double perPass = 0, perPassPixel = 0, perTriangle = 0;
  double perLight = 0, perPixel = 0, perAccumulated = 0;

  [[nodiscard]] double buildMs(const CostFeatures& f) const {
    return build0 + perShadow * f.shadows + perVertex * f.projectedVertices;
  }
  [[nodiscard]] double rasterMs(const CostFeatures& f) const {
    return perPass * f.passes + perPassPixel * f.passPixels + perTriangle * f.passTriangles;
  }
  [[nodiscard]] double shadowMs(const CostFeatures& f) const {
    return perLight * f.lights + perPixel * f.shadowPixels + perAccumulated * f.accumulatedPixels;
  }
  [[nodiscard]] double totalMs(const CostFeatures& f) const { return buildMs(f) + rasterMs(f) + shadowMs(f); }
};

// BEGIN calibrated by bench_projection
inline constexpr CostModel kCalibratedCostModel{
    /*build0=*/0.04005, /*perShadow=*/0.003287, /*perVertex=*/7.318e-05,
    /*perPass=*/0.007598, /*perPassPixel=*/1.215e-06, /*perTriangle=*/0.0001669,
    /*perLight=*/0, /*perPixel=*/2.669e-06, /*perAccumulated=*/6.633e-07,
};
// END calibrated by bench_projection

}  // namespace penumbra
