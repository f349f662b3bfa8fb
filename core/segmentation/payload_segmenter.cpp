// PayloadSegmenter: gravity alignment, CSF, height bands, DBSCAN, band cylinders, NMS, assignment.
#include "core/segmentation/payload_segmenter.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "core/algo/circle_fitters.hpp"
#include "core/base/buffer_bytes.hpp"
#include "core/geometry/pose_math.hpp"

namespace sylva {
namespace {

bool finite(const Point3f& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.z_m);
}

Point3f rotate(const Eigen::Matrix3f& r, const Point3f& p) {
  const Eigen::Vector3f v = r * Eigen::Vector3f(p.x_m, p.y_m, p.z_m);
  return {v.x(), v.y(), v.z()};
}

bool same_cylinder(const BandCylinder& a, const BandCylinder& b) {
  return a.bottom_m.x_m == b.bottom_m.x_m && a.bottom_m.y_m == b.bottom_m.y_m &&
         a.bottom_m.z_m == b.bottom_m.z_m && a.top_m.x_m == b.top_m.x_m &&
         a.top_m.y_m == b.top_m.y_m && a.top_m.z_m == b.top_m.z_m && a.radius_m == b.radius_m;
}

Status check_config(const MethodConfig& config, std::size_t max_points) {
  const SegmentationConfig& s = config.segmentation;
  if (max_points > std::numeric_limits<std::uint32_t>::max()) {
    return fail(ErrorCode::kInvalidArgument, "payload segmenter: max_points " +
                                                 std::to_string(max_points) +
                                                 " exceeds the 32-bit point indices");
  }
  for (int b = 0; b < 3; ++b) {
    const double lo = s.band_low_m[static_cast<std::size_t>(b)];
    const double hi = s.band_high_m[static_cast<std::size_t>(b)];
    if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi)) {
      return fail(ErrorCode::kInvalidArgument,
                  "segmentation.band_low_m/band_high_m[" + std::to_string(b) +
                      "]: expected low < high, found " + std::to_string(lo) + " and " +
                      std::to_string(hi));
    }
  }
  if (s.min_supporting_bands < 1 || s.min_supporting_bands > 3) {
    return fail(ErrorCode::kInvalidArgument,
                "segmentation.min_supporting_bands: expected 1, 2 or 3, found " +
                    std::to_string(s.min_supporting_bands));
  }
  if (s.min_cluster_points < 1) {
    return fail(ErrorCode::kInvalidArgument,
                "segmentation.min_cluster_points: expected >= 1, found " +
                    std::to_string(s.min_cluster_points));
  }
  if (s.band_point_stride < 1) {
    return fail(ErrorCode::kInvalidArgument,
                "segmentation.band_point_stride: expected >= 1, found " +
                    std::to_string(s.band_point_stride));
  }
  if (!(s.dbscan_eps_m > 0.0) || s.dbscan_min_points < 1) {
    return fail(ErrorCode::kInvalidArgument,
                "segmentation.dbscan_eps_m/dbscan_min_points: expected > 0 and >= 1");
  }
  if (!(s.nms_radius_m >= 0.0) || !(s.assignment_max_distance_m >= 0.0)) {
    return fail(ErrorCode::kInvalidArgument,
                "segmentation.nms_radius_m/assignment_max_distance_m: expected >= 0");
  }
  if (s.max_band_points < 1) {
    return fail(ErrorCode::kInvalidArgument, "segmentation.max_band_points: expected >= 1");
  }
  if (!std::isfinite(config.reconstruction.dbh_height_m)) {
    return fail(ErrorCode::kInvalidArgument, "reconstruction.dbh_height_m: expected a number");
  }
  return ok_status();
}

/// Whether candidates of two different bands describe the same stem: their axes, both taken at
/// the height halfway between the bands' middles, are within the support distance, and their
/// radii within a factor two (taper between bands is far less, a branch beside a stem more).
bool axes_agree(const CylinderCandidate& a, const CylinderCandidate& b,
                const SegmentationConfig& seg) {
  const auto mid = [&](std::uint32_t band) {
    return 0.5 * (seg.band_low_m[band] + seg.band_high_m[band]);
  };
  const double z = 0.5 * (mid(a.band) + mid(b.band));
  const Point3d pa = axis_at_height(a.cylinder, z);
  const Point3d pb = axis_at_height(b.cylinder, z);
  const double ra = a.cylinder.radius_m, rb = b.cylinder.radius_m;
  if (ra > 2.0 * rb || rb > 2.0 * ra) return false;
  const double tolerance = std::max(seg.band_support_min_distance_m, 0.5 * (ra + rb));
  return std::hypot(pa.x_m - pb.x_m, pa.y_m - pb.y_m) <= tolerance;
}

/// A full-density point count at the band stride: divided by it, rounded up, at least 1.
std::int32_t strided_count(std::int32_t count, const SegmentationConfig& seg) {
  return std::max<std::int32_t>(1, (count + seg.band_point_stride - 1) / seg.band_point_stride);
}

}  // namespace

Status PayloadSegmenter::configure(const MethodConfig& config, std::size_t max_points,
                                   std::size_t lanes, double max_extent_m) {
  configured_ = false;
  terrain_ = nullptr;
  if (Status s = check_config(config, max_points); !s.ok()) return s;
  if (lanes < 1 || lanes > kMaxLanes) {
    return fail(ErrorCode::kInvalidArgument, "payload segmenter: lanes: expected 1 .. " +
                                                 std::to_string(kMaxLanes) + ", found " +
                                                 std::to_string(lanes));
  }
  std::uint32_t cloth_cells = config.terrain.max_cloth_cells;
  if (max_extent_m > 0.0 && std::isfinite(max_extent_m) &&
      config.terrain.cloth_resolution_m > 0.0) {
    // A square of side 2 max_extent_m (plus a cell of rounding) around the sensor.
    const double side_m = 2.0 * max_extent_m + config.terrain.cloth_resolution_m;
    const std::uint64_t needed =
        Csf::cells_needed(side_m, side_m, config.terrain.cloth_resolution_m, nullptr, nullptr);
    cloth_cells = static_cast<std::uint32_t>(std::min<std::uint64_t>(needed, cloth_cells));
  }
  if (Status s = csf_.configure(max_points, config.terrain, cloth_cells, lanes); !s.ok()) {
    return s;
  }
  config_ = config;
  max_points_ = max_points;
  const SegmentationConfig& seg = config.segmentation;
  band_capacity_ = std::min<std::size_t>(max_points, seg.max_band_points);
  dbscan_ = std::make_unique<Dbscan>(seg.dbscan_eps_m, strided_count(seg.dbscan_min_points, seg),
                                     band_capacity_);
  const std::size_t slice_points = std::min(max_points, kMaxSlicePoints);
  band_fitter_ = std::make_unique<BandCylinderFitter>(seg, slice_points);
  fitter_ = make_circle_fitter(config.reconstruction.fitter, config.rht, slice_points);
  lanes_ = lanes;
  lane_band_fitters_.clear();
  lane_fitters_.clear();
  for (std::size_t lane = 1; lane < lanes; ++lane) {
    lane_band_fitters_.push_back(std::make_unique<BandCylinderFitter>(seg, slice_points));
    lane_fitters_.push_back(
        make_circle_fitter(config.reconstruction.fitter, config.rht, slice_points));
  }
  // The per-point scratch is written before it is read: sized without touching it, so a payload
  // smaller than max_points leaves the rest of the pages untouched (not resident).
  const auto scratch = [max_points](auto& buffer) {
    buffer.allocate(max_points);
    (void)buffer.try_resize_for_overwrite(max_points);
  };
  scratch(work_);
  scratch(source_);
  band_.assign(band_capacity_, Point3f{});
  scratch(labels_);
  scratch(cluster_points_);
  scratch(cluster_indices_);
  scratch(normalised_of_);
  slice_.allocate(slice_points);
  lane_slices_.clear();
  lane_slices_.resize(lanes - 1);
  for (FixedVector<Point2f>& slice : lane_slices_) slice.allocate(slice_points);
  cluster_point_count_ = 0;
  // Bands are disjoint in height and a cluster has at least max(min_cluster_points,
  // dbscan_min_points) points, which bounds the candidates of one payload.
  const auto per_cluster = static_cast<std::size_t>(std::max(
      strided_count(seg.min_cluster_points, seg), strided_count(seg.dbscan_min_points, seg)));
  const std::size_t max_candidates = max_points / per_cluster + 3;
  // A band's cluster sizes (at most one per band point), later one end per kept axis.
  offsets_.assign(std::max(band_capacity_, max_candidates), 0);
  candidates_.allocate(max_candidates);
  support_.allocate(max_candidates);
  kept_candidate_.allocate(max_candidates);
  kept_.allocate(max_candidates);
  kept_fitness_.allocate(max_candidates);
  clusters_.allocate(max_candidates);
  fit_tasks_.allocate(max_candidates);
  axis_tasks_.allocate(max_candidates);
  assign_tasks_.allocate(kAssignChunksPerLane * lanes);
  axis_index_.configure();
  configured_ = true;
  return ok_status();
}

std::uint64_t PayloadSegmenter::buffer_bytes() const noexcept {
  std::uint64_t lane_slices_bytes = 0;
  for (const FixedVector<Point2f>& slice : lane_slices_)
    lane_slices_bytes += sylva::buffer_bytes(slice);
  return csf_.buffer_bytes() + (dbscan_ ? dbscan_->buffer_bytes() : 0) +
         buffer_bytes_of(work_, source_, band_, labels_, offsets_, cluster_points_,
                         cluster_indices_, normalised_of_, slice_, candidates_, support_,
                         kept_candidate_, kept_, kept_fitness_, clusters_, fit_tasks_, axis_tasks_,
                         assign_tasks_) +
         lane_slices_bytes + axis_index_.buffer_bytes();
}

void PayloadSegmenter::fit_task(void* self_ptr, std::size_t task, std::size_t lane) {
  PayloadSegmenter& self = *static_cast<PayloadSegmenter*>(self_ptr);
  FitTask& t = self.fit_tasks_[task];
  CircleFitter& fitter = lane == 0 ? *self.fitter_ : *self.lane_fitters_[lane - 1];
  BandCylinderFitter& band_fitter =
      lane == 0 ? *self.band_fitter_ : *self.lane_band_fitters_[lane - 1];
  fitter.reseed(self.config_.rht.seed);  // each cluster's fit independent of the others
  const std::uint64_t truncated_before = band_fitter.truncated_slices();
  t.fit = band_fitter.fit(std::span<const Point3f>(self.cluster_points_.data() + t.begin, t.count),
                          fitter);
  t.truncated_slices = band_fitter.truncated_slices() - truncated_before;
}

void PayloadSegmenter::assign_task(void* self_ptr, std::size_t task, std::size_t /*lane*/) {
  PayloadSegmenter& self = *static_cast<PayloadSegmenter*>(self_ptr);
  AssignTask& t = self.assign_tasks_[task];
  t.stats =
      assign_to_axes(self.assign_points_.subspan(t.begin, t.end - t.begin), self.kept_.span(),
                     self.config_.segmentation.assignment_max_distance_m,
                     self.assign_labels_.subspan(t.begin, t.end - t.begin), &self.axis_index_);
}

void PayloadSegmenter::rotate_task(void* context, std::size_t task, std::size_t /*lane*/) {
  const RotateContext& ctx = *static_cast<const RotateContext*>(context);
  const AssignTask& t = ctx.self->assign_tasks_[task];
  for (std::size_t i = t.begin; i < t.end; ++i)
    ctx.self->work_[i] = rotate(ctx.r_gs, ctx.points[i]);
}

void PayloadSegmenter::axis_task(void* context, std::size_t a, std::size_t lane) {
  const AxisContext& ctx = *static_cast<const AxisContext*>(context);
  PayloadSegmenter& self = *ctx.self;
  AxisTask& t = self.axis_tasks_[a];
  CircleFitter& fitter = lane == 0 ? *self.fitter_ : *self.lane_fitters_[lane - 1];
  FixedVector<Point2f>& slice = lane == 0 ? self.slice_ : self.lane_slices_[lane - 1];
  // Axis points: where the stem is at normalised height dbh_m. A band cylinder's axis comes from
  // two circles 0.6-0.8 m apart, so extrapolating it from the upper bands to breast height
  // multiplies the circles' centre errors (several cm on thin stems); when the cluster has points
  // in the slice at dbh_m, one windowed circle fit there gives the centre instead.
  const SegmentationConfig& seg = self.config_.segmentation;
  const double dbh_m = ctx.dbh_m;
  const double half_slice = 0.5 * seg.cylinder_slice_thickness_m;
  SegmentedCluster& out = self.clusters_[a];
  Point3d axis = axis_at_height(self.kept_[a], dbh_m);
  // A kept cylinder of an upper band reaches breast height only by extrapolating its axis over
  // metres, where a few degrees of tilt error become decimetres (and the windowed fit below
  // then finds no points). The fittest candidate of the band that holds breast height and
  // agrees with it gives the start instead.
  if (a < self.kept_candidate_.size()) {
    const CylinderCandidate& kept = self.candidates_[self.kept_candidate_[a]];
    const CylinderCandidate* best = nullptr;
    for (const CylinderCandidate& c : self.candidates_) {
      if (!(seg.band_low_m[c.band] <= dbh_m && dbh_m <= seg.band_high_m[c.band])) continue;
      if (c.band == kept.band || !axes_agree(c, kept, seg)) continue;
      if (best == nullptr || c.fitness > best->fitness) best = &c;
    }
    if (best != nullptr &&
        !(seg.band_low_m[kept.band] <= dbh_m && dbh_m <= seg.band_high_m[kept.band])) {
      axis = axis_at_height(best->cylinder, dbh_m);
      t.from_breast_band = true;
    }
  }
  const double r = self.kept_[a].radius_m;
  slice.clear();
  for (std::uint32_t j = out.first_point; j < out.first_point + out.point_count; ++j) {
    const Point3f& q = self.work_[self.normalised_of_[j]];
    if (std::abs(static_cast<double>(q.z_m) - dbh_m) > half_slice) continue;
    if (std::hypot(q.x_m - axis.x_m, q.y_m - axis.y_m) > 1.5 * r + 0.05) continue;
    if (!slice.try_push_back(Point2f{q.x_m, q.y_m})) break;
  }
  if (slice.size() >= 3) {
    CircleWindow window;
    window.active = true;
    window.previous = Circle{axis.x_m, axis.y_m, r};
    window.max_centre_step_m = std::max(0.05, 0.5 * r);
    window.radius_low = 0.7;
    window.radius_high = 1.3;
    fitter.reseed(self.config_.rht.seed);
    const CircleFitResult fit =
        fitter.fit(slice.span(), window, seg.min_radius_m, seg.max_radius_m);
    if (fit.found) {
      axis.x_m = fit.circle.cx_m;
      axis.y_m = fit.circle.cy_m;
      t.refined = true;
    }
  }
  std::optional<double> ground = ctx.terrain->height_at(axis.x_m, axis.y_m);
  if (!ground && out.point_count > 0) {
    // Cloth unknown under the axis (payload edge): the mean terrain under its points.
    double sum = 0.0;
    for (std::uint32_t j = out.first_point; j < out.first_point + out.point_count; ++j) {
      const Point3f g = rotate(ctx.r_gs, self.cluster_points_[j]);
      sum += ctx.terrain->height_at(g.x_m, g.y_m).value_or(0.0);
    }
    ground = sum / static_cast<double>(out.point_count);
  }
  const Point3f axis_g{static_cast<float>(axis.x_m), static_cast<float>(axis.y_m),
                       static_cast<float>(ground.value_or(0.0) + dbh_m)};
  out.axis_point_sensor = rotate(ctx.r_sg, axis_g);
  out.radius_m = static_cast<float>(self.kept_[a].radius_m);
  out.fitness = a < self.kept_fitness_.size() ? self.kept_fitness_[a] : 0.0f;
}

Result<SegmentationStats> PayloadSegmenter::process(std::span<const Point3f> points,
                                                    const Pose& map_from_sensor,
                                                    const std::function<bool()>& should_stop,
                                                    TaskRunner* runner) {
  TaskRunner in_order;
  TaskRunner& tasks = runner != nullptr && runner->lanes() <= lanes_ ? *runner : in_order;
  clusters_.clear();
  candidates_.clear();
  kept_.clear();
  kept_fitness_.clear();
  cluster_point_count_ = 0;
  terrain_ = nullptr;
  if (!configured_) {
    return fail(ErrorCode::kInvalidArgument, "payload segmenter: process() before configure()");
  }
  if (points.size() > max_points_) {
    return fail(ErrorCode::kCapacity, "payload segmenter: " + std::to_string(points.size()) +
                                          " points exceed the configured capacity of " +
                                          std::to_string(max_points_));
  }
  SegmentationStats stats;
  stats.points = points.size();
  const std::size_t n = points.size();

  // 1. Sensor frame -> G: R_G^T R_S (same origin, so no translation).
  const Eigen::Matrix3d r_map_sensor = to_isometry(map_from_sensor).rotation();
  const Eigen::Matrix3d r_map_g = to_isometry(gravity_aligned(map_from_sensor)).rotation();
  const Eigen::Matrix3d r_gs_d = r_map_g.transpose() * r_map_sensor;
  const Eigen::Matrix3f r_gs = r_gs_d.cast<float>();
  const Eigen::Matrix3f r_sg = r_gs.transpose();
  {  // Per point independent: contiguous chunks as tasks.
    RotateContext context{this, points, r_gs};
    const std::size_t chunks = tasks.lanes() == 1 ? 1 : assign_tasks_.capacity();
    assign_tasks_.clear();
    for (std::size_t t = 0; t < chunks; ++t) {
      (void)assign_tasks_.try_push_back(AssignTask{n * t / chunks, n * (t + 1) / chunks, {}});
    }
    tasks.run(assign_tasks_.size(), &PayloadSegmenter::rotate_task, &context);
  }

  // 2. CSF in G.
  Result<CsfResult> csf =
      csf_.process(std::span<const Point3f>(work_.data(), n), should_stop, &tasks);
  if (!csf.ok()) return std::move(csf).error();
  const CsfResult& cloth_result = csf.value();
  terrain_ = cloth_result.cloth;
  stats.csf_stopped_early = cloth_result.stats.stopped_early;
  stats.csf_iterations = static_cast<std::uint32_t>(std::max(0, cloth_result.stats.iterations_run));
  stats.non_finite_points = cloth_result.stats.non_finite;
  const TerrainGrid& terrain = *terrain_;

  // 3. Height-normalise the finite non-ground points, compacting work_ in place (j <= i).
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Point3f p = work_[i];
    if (!finite(p)) continue;  // counted by CSF
    if (cloth_result.labels[i] == kLabelGround) {
      ++stats.ground_points;
      continue;
    }
    const std::optional<double> h = terrain.height_at(p.x_m, p.y_m);
    if (!h) {
      ++stats.no_terrain_points;
      continue;
    }
    work_[m] = {p.x_m, p.y_m, static_cast<float>(static_cast<double>(p.z_m) - *h)};
    source_[m] = static_cast<std::uint32_t>(i);
    ++m;
  }
  const std::span<const Point3f> normalised(work_.data(), m);

  // 4. Bands: DBSCAN, then a band cylinder per large enough cluster. cluster_points_ is scratch
  // here (the band sorted by cluster); it receives the output only in step 6.
  const SegmentationConfig& seg = config_.segmentation;
  std::uint32_t next_id = 0;
  for (std::uint32_t b = 0; b < 3; ++b) {
    const auto lo = static_cast<float>(seg.band_low_m[b]);
    const auto hi = static_cast<float>(seg.band_high_m[b]);
    const auto in_band = [lo, hi](const Point3f& p) { return p.z_m >= lo && p.z_m <= hi; };
    // Every band_point_stride-th band point (all of them by default).
    const auto base_stride = static_cast<std::size_t>(seg.band_point_stride);
    std::size_t k = 0, in_band_count = 0;
    for (const Point3f& p : normalised) {
      if (!in_band(p)) continue;
      if (in_band_count++ % base_stride == 0 && k < band_capacity_) band_[k++] = p;
    }
    const std::size_t wanted = (in_band_count + base_stride - 1) / base_stride;
    if (wanted > band_capacity_) {
      // Over capacity: every stride-th band point instead, spread over the whole band (the first
      // band_capacity_ would be one end of the payload only).
      const std::size_t stride = (in_band_count + band_capacity_ - 1) / band_capacity_;
      k = 0;
      std::size_t seen = 0;
      for (const Point3f& p : normalised) {
        if (!in_band(p)) continue;
        if (seen++ % stride == 0) band_[k++] = p;
      }
      stats.thinned_band_points += wanted - k;
    }
    stats.band_points[b] = in_band_count;
    if (k == 0) continue;
    const std::span<std::int32_t> labels(labels_.data(), k);
    const std::span<std::uint32_t> sizes(offsets_.data(), k);
    Result<DbscanStats> db =
        dbscan_->cluster(std::span<const Point3f>(band_.data(), k), labels, sizes, &tasks);
    if (!db.ok()) return std::move(db).error();
    const std::size_t n_clusters = db.value().clusters;
    stats.band_clusters[b] = n_clusters;
    // Counting sort by label: sizes -> starts -> (after the scatter) ends.
    std::uint32_t running = 0;
    for (std::size_t c = 0; c < n_clusters; ++c) {
      const std::uint32_t size = sizes[c];
      sizes[c] = running;
      running += size;
    }
    for (std::size_t i = 0; i < k; ++i) {
      if (labels[i] == Dbscan::kNoise) continue;
      cluster_points_[sizes[static_cast<std::size_t>(labels[i])]++] = band_[i];
    }
    // The fits of the band's clusters are independent (fit_task): run them as tasks, then take
    // their results in cluster order.
    fit_tasks_.clear();
    for (std::size_t c = 0; c < n_clusters; ++c) {
      const std::uint32_t begin = c == 0 ? 0 : sizes[c - 1];
      const std::uint32_t count = sizes[c] - begin;
      if (count < static_cast<std::uint32_t>(strided_count(seg.min_cluster_points, seg))) {
        ++stats.small_clusters;
        continue;
      }
      // The capacity is a proven bound (see configure): failing here is a bug.
      if (!fit_tasks_.try_push_back(FitTask{begin, count, static_cast<std::uint32_t>(c), {}, 0})) {
        return fail(ErrorCode::kInternal, "payload segmenter: fit task bound exceeded");
      }
    }
    tasks.run(fit_tasks_.size(), &PayloadSegmenter::fit_task, this);
    for (const FitTask& t : fit_tasks_) {
      const std::uint32_t count = t.count;
      const CylinderFit& fit = t.fit;
      stats.truncated_slices += t.truncated_slices;
      if (!fit.ok()) {
        ++stats.rejected_candidates;
        stats.rejected_by_fitness += fit.reject == CylinderReject::kFitness ? 1 : 0;
        continue;
      }
      // The capacity is a proven bound (see configure): failing here is a bug.
      if (!candidates_.try_push_back(
              CylinderCandidate{fit.cylinder, fit.fitness, count, b, t.cluster, next_id++})) {
        return fail(ErrorCode::kInternal, "payload segmenter: candidate bound exceeded");
      }
      ++stats.candidates;
    }
  }

  // 5. Band support: a candidate stays only when candidates of min_supporting_bands different
  // bands (its own included) agree on its axis. A stem shows in every band below its crown;
  // shrubs, stubs, saplings' tops and branch forks in one. Compacted in place, order kept.
  if (seg.min_supporting_bands > 1) {
    support_.clear();
    for (const CylinderCandidate& c : candidates_) {
      (void)support_.try_push_back(static_cast<std::uint8_t>(1u << c.band));
    }
    for (std::size_t i = 0; i < candidates_.size(); ++i) {
      for (std::size_t j = i + 1; j < candidates_.size(); ++j) {
        if (candidates_[i].band == candidates_[j].band) continue;
        if (!axes_agree(candidates_[i], candidates_[j], seg)) continue;
        support_[i] = static_cast<std::uint8_t>(support_[i] | (1u << candidates_[j].band));
        support_[j] = static_cast<std::uint8_t>(support_[j] | (1u << candidates_[i].band));
      }
    }
    std::size_t kept_candidates = 0;
    for (std::size_t i = 0; i < candidates_.size(); ++i) {
      if (std::popcount(static_cast<unsigned>(support_[i])) < seg.min_supporting_bands) {
        ++stats.unsupported_candidates;
        continue;
      }
      candidates_[kept_candidates++] = candidates_[i];
    }
    candidates_.truncate(kept_candidates);
  }

  // 6. NMS over every band's candidates at breast height.
  const double dbh_m = config_.reconstruction.dbh_height_m;
  std::uint32_t overflow = 0;
  suppress_non_maxima(candidates_.span(), dbh_m, seg.nms_radius_m, kept_, overflow);
  stats.kept_axes = kept_.size();
  stats.suppressed_candidates = candidates_.size() - kept_.size();
  // kept_ is a subsequence of the (now sorted) candidates: walk both for the fitness values.
  {
    std::size_t k = 0;
    kept_candidate_.clear();
    for (std::size_t i = 0; i < candidates_.size(); ++i) {
      const CylinderCandidate& c = candidates_[i];
      if (k < kept_.size() && same_cylinder(c.cylinder, kept_[k])) {
        if (!kept_fitness_.try_push_back(static_cast<float>(c.fitness))) break;
        (void)kept_candidate_.try_push_back(static_cast<std::uint32_t>(i));
        ++k;
      }
    }
  }

  // 7. Nearest-axis assignment of every normalised point, then one cluster per axis.
  const std::span<std::int32_t> axis_of(labels_.data(), m);
  {  // Per point independent: contiguous chunks as tasks, their counts summed.
    float z_low = std::numeric_limits<float>::infinity(), z_high = -z_low;
    for (const Point3f& p : normalised) {
      if (!std::isfinite(p.z_m)) continue;
      z_low = std::min(z_low, p.z_m);
      z_high = std::max(z_high, p.z_m);
    }
    // The nearest axis by rings of grid cells (exact; the axes stay as they are until the tasks
    // end). Too many cells: every point visits every axis instead, as without the index.
    (void)axis_index_.build(kept_.span(), z_low, z_high);
    assign_points_ = normalised;
    assign_labels_ = axis_of;
    assign_tasks_.clear();
    const std::size_t chunks = tasks.lanes() == 1 ? 1 : assign_tasks_.capacity();
    for (std::size_t t = 0; t < chunks; ++t) {
      (void)assign_tasks_.try_push_back(AssignTask{m * t / chunks, m * (t + 1) / chunks, {}});
    }
    tasks.run(assign_tasks_.size(), &PayloadSegmenter::assign_task, this);
    for (const AssignTask& t : assign_tasks_) {
      stats.assigned_points += t.stats.assigned;
      stats.unassigned_points += t.stats.unassigned;
    }
  }
  const std::size_t n_axes = kept_.size();
  const std::span<std::uint32_t> ends(offsets_.data(), n_axes);
  std::fill(ends.begin(), ends.end(), 0u);
  for (const std::int32_t a : axis_of) {
    if (a >= 0) ++ends[static_cast<std::size_t>(a)];
  }
  std::uint32_t running = 0;
  for (std::size_t a = 0; a < n_axes; ++a) {
    const std::uint32_t size = ends[a];
    if (!clusters_.try_push_back(SegmentedCluster{running, size, {}, 0.0f, 0.0f})) {
      return fail(ErrorCode::kInternal, "payload segmenter: cluster bound exceeded");
    }
    ends[a] = running;
    running += size;
  }
  for (std::size_t i = 0; i < m; ++i) {
    if (axis_of[i] < 0) continue;
    const std::uint32_t slot = ends[static_cast<std::size_t>(axis_of[i])]++;
    // The input point itself: undoing the normalisation and the rotation exactly.
    cluster_points_[slot] = points[source_[i]];
    cluster_indices_[slot] = source_[i];
    normalised_of_[slot] = static_cast<std::uint32_t>(i);
  }
  cluster_point_count_ = running;

  // Axis points: one task per kept axis (axis_task), each independent of the others.
  axis_tasks_.clear();
  for (std::size_t a = 0; a < n_axes; ++a) (void)axis_tasks_.try_push_back(AxisTask{});
  AxisContext axis_context{this, &terrain, r_gs, r_sg, dbh_m};
  tasks.run(axis_tasks_.size(), &PayloadSegmenter::axis_task, &axis_context);
  for (const AxisTask& t : axis_tasks_) {
    stats.axis_points_from_breast_band += t.from_breast_band ? 1 : 0;
    stats.refined_axis_points += t.refined ? 1 : 0;
  }
  return stats;
}

}  // namespace sylva
