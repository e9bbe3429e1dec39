#include "uvbrush/param/pack.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "uvbrush/errors.h"

namespace uvbrush {
namespace {

// Places boxes of sides k * (w, h) plus the gutter on shelves; true when they fit in the unit
// square, with the lower-left corners of the padded cells in *at.
bool shelf_fit(const std::vector<Eigen::Vector2d>& unit_size, const std::vector<int>& order, double k, double gutter,
               std::vector<Eigen::Vector2d>* at, int* shelves) {
  double x = 0, y = 0, row = 0;
  int rows = 1;
  for (int i : order) {
    const double w = k * unit_size[i].x() + gutter, h = k * unit_size[i].y() + gutter;
    if (w > 1 || h > 1) return false;
    if (x + w > 1) {  // next shelf
      y += row, x = 0, row = 0, ++rows;
    }
    if (y + h > 1) return false;
    (*at)[i] = {x, y};
    x += w;
    row = std::max(row, h);
  }
  *shelves = rows;
  return true;
}

}  // namespace

PackResult pack_charts(const std::vector<ChartToPack>& charts, const PackOptions& options) {
  if (charts.empty()) throw InvalidInput("pack_charts: no chart to pack");
  const int n = static_cast<int>(charts.size());
  double total_3d = 0;
  for (const ChartToPack& c : charts) total_3d += c.area_3d;
  std::vector<Eigen::Vector2d> unit_size(n);  // box sides at density 1 (scale sqrt(share_3d / area_uv))
  std::vector<double> unit_scale(n);
  for (int i = 0; i < n; ++i) {
    const ChartToPack& c = charts[i];
    if (!(c.area_uv > 0) || !(c.area_3d > 0) || !((c.hi - c.lo).minCoeff() > 0))
      throw InvalidInput("pack_charts: chart " + std::to_string(i) + " has no area");
    unit_scale[i] = std::sqrt(c.area_3d / total_3d / c.area_uv);
    unit_size[i] = unit_scale[i] * (c.hi - c.lo);
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return unit_size[a].y() > unit_size[b].y(); });
  const double gutter = options.gutter_texels / options.texture_size;
  std::vector<Eigen::Vector2d> at(n), best_at(n);
  int shelves = 0, best_shelves = 0;
  // At k = 1 the charts' areas sum to 1: nothing larger fits. Bisection on k (the fit is
  // monotone in k for a fixed order, up to the shelf breaks, which the bracket tolerates).
  double lo = 0, hi = 1;
  for (int it = 0; it < 60 && hi - lo > 1e-9 * hi; ++it) {
    const double k = 0.5 * (lo + hi);
    if (shelf_fit(unit_size, order, k, gutter, &at, &shelves)) lo = k, best_at = at, best_shelves = shelves;
    else hi = k;
  }
  if (!(lo > 0))
    throw InvalidInput("pack_charts: " + std::to_string(n) + " charts do not fit with a gutter of " +
                       std::to_string(options.gutter_texels) + " texels at texture size " + std::to_string(options.texture_size) +
                       " (a smaller gutter or a larger texture size)");
  PackResult r;
  r.offset.resize(n);
  r.scale.resize(n);
  r.shelves = best_shelves;
  double uv_area = 0;
  for (int i = 0; i < n; ++i) {
    r.scale[i] = lo * unit_scale[i];
    r.offset[i] = best_at[i] + Eigen::Vector2d::Constant(0.5 * gutter);
    uv_area += r.scale[i] * r.scale[i] * charts[i].area_uv;
  }
  r.efficiency = uv_area;
  return r;
}

}  // namespace uvbrush
