// Mission <-> TreeStore (see store_replay.hpp).
#include "rt/pipeline/store_replay.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "core/algo/circle_fitters.hpp"

namespace sylva {

store::PayloadRecord to_store_record(const PayloadObservation& o) {
  store::PayloadRecord r;
  r.stamp_ns = o.stamp_ns;
  r.map_from_sensor = o.map_from_sensor;
  r.path_sensor.assign(o.path_sensor.begin(), o.path_sensor.end());
  r.clusters.reserve(o.clusters.size());
  for (const SegmentedCluster& c : o.clusters) {
    store::ClusterRecord cr;
    cr.axis_point_sensor = c.axis_point_sensor;
    cr.radius_m = c.radius_m;
    cr.fitness = c.fitness;
    const auto points = o.cluster_points.subspan(c.first_point, c.point_count);
    cr.points_sensor.assign(points.begin(), points.end());
    r.clusters.push_back(std::move(cr));
  }
  if (o.local_terrain != nullptr) {
    const TerrainGrid& g = *o.local_terrain;
    r.terrain = {g.origin_x_m, g.origin_y_m, g.resolution_m,  g.nx,
                 g.ny,         g.height_m,   g.ground_support};
  }
  return r;
}

StoreRecorder::StoreRecorder(store::TreeStore& store, Mission& mission)
    : store_(store), mission_(mission) {
  mission_.set_payload_observer([this](const PayloadObservation& o) { on_payload(o); });
}

void StoreRecorder::on_payload(const PayloadObservation& o) {
  const PoseGraphView& poses = mission_.poses();
  if (poses.version() != stored_pose_version_ && !poses.empty()) {
    if (auto s = store_.append_pose_graph(poses.version(), poses.keyframes()); s) {
      stored_pose_version_ = poses.version();
    }
  }
  // The resume bound commits with its payload: a crash between two commits once left a stored
  // payload without its bound, and the resumed mission accumulated and stored its scans again.
  const store::MetaEntry bound[] = {{"last_scan_ns", std::to_string(o.last_scan_ns)}};
  if (auto s = store_.append_payload(to_store_record(o), bound); !s) {
    ++failures_;
    if (s.error().message != last_error_) {
      std::fprintf(stderr, "sylva: warning: tree store: %s\n", s.error().message.c_str());
      last_error_ = s.error().message;
    }
    return;
  }
  ++appended_;
}

Status StoreRecorder::mark_finished() { return store_.set_meta("finished", "1"); }

Result<ResumePoint> load_resume_point(const store::TreeStore& store) {
  ResumePoint point;
  auto contents = store.load();
  if (!contents) return std::move(contents).error();
  point.contents = std::move(*contents);
  auto last = store.meta("last_scan_ns");
  if (!last) return std::move(last).error();
  if (*last) {
    char* end = nullptr;
    const long long v = std::strtoll((*last)->c_str(), &end, 10);
    if (end == (*last)->c_str() || *end != '\0') {
      return fail(ErrorCode::kParse, store.path() +
                                         ": meta 'last_scan_ns': expected an integer "
                                         "stamp (ns), found \"" +
                                         **last + "\"");
    }
    point.last_scan_ns = static_cast<StampNs>(v);
  }
  auto finished = store.meta("finished");
  if (!finished) return std::move(finished).error();
  point.finished = *finished && **finished == "1";
  return point;
}

Status StoreRecorder::finish(const Point3d& output_offset_m, bool reconstruct_all) {
  const PoseGraphView& poses = mission_.poses();
  if (!poses.empty()) {
    if (auto s = store_.append_pose_graph(poses.version(), poses.keyframes()); !s) return s;
  }
  char offset[128];
  std::snprintf(offset, sizeof offset, "%.17g %.17g %.17g", output_offset_m.x_m,
                output_offset_m.y_m, output_offset_m.z_m);
  if (auto s = store_.set_meta("output_offset_m", offset); !s) return s;
  return store_.set_meta("reconstruct_all", reconstruct_all ? "1" : "0");
}

ReplayedMission::ReplayedMission() = default;
ReplayedMission::~ReplayedMission() = default;

MissionState ReplayedMission::state() {
  MissionState s;
  s.trees = &trees_;
  s.results = &results_;
  s.terrain = &terrain_.grid();
  s.poses = &poses_;
  s.output_offset_m = output_offset_m_;
  return s;
}

std::vector<StampedPose> stored_keyframes(const store::StoreContents& contents, bool use_graph) {
  std::vector<StampedPose> keyframes;
  if (use_graph && contents.pose_graph) keyframes = contents.pose_graph->keyframes;
  const auto by_stamp = [](const StampedPose& a, const StampedPose& b) {
    return a.stamp_ns < b.stamp_ns;
  };
  std::sort(keyframes.begin(), keyframes.end(), by_stamp);
  const StampNs last =
      keyframes.empty() ? std::numeric_limits<StampNs>::min() : keyframes.back().stamp_ns;
  for (const store::PayloadRecord& p : contents.payloads) {
    if (p.stamp_ns > last) keyframes.push_back({p.stamp_ns, p.map_from_sensor});
  }
  std::sort(keyframes.begin(), keyframes.end(), by_stamp);
  return keyframes;
}

Result<StoredClusterCounts> associate_stored_clusters(const store::StoreContents& contents,
                                                      TreeManager& trees) {
  StoredClusterCounts counts;
  PoseGraphView as_processed;
  for (const store::PayloadRecord& p : contents.payloads) {
    if (auto s = trees.add_payload(p.stamp_ns, p.path_sensor); !s) {
      return fail(s.error().code,
                  "stored payload " + std::to_string(p.stamp_ns) + ": " + s.error().describe());
    }
    ++counts.payloads;
    if (as_processed.empty() || p.stamp_ns > as_processed.last_stamp_ns()) {
      as_processed.append({p.stamp_ns, p.map_from_sensor});
    }
    for (const store::ClusterRecord& c : p.clusters) {
      ClusterInput input;
      input.payload_stamp_ns = p.stamp_ns;
      input.points_sensor = c.points_sensor;
      input.axis_point_sensor = c.axis_point_sensor;
      input.radius_m = c.radius_m;
      input.fitness = c.fitness;
      if (trees.add_cluster(input, as_processed)) {
        ++counts.clusters;
      } else {
        ++counts.rejected;
      }
    }
  }
  return counts;
}

std::optional<TerrainGrid> stored_terrain(const store::GridRecord& grid) {
  if (grid.nx == 0 || grid.ny == 0) return std::nullopt;
  TerrainGrid local;
  local.origin_x_m = grid.origin_x_m;
  local.origin_y_m = grid.origin_y_m;
  local.resolution_m = grid.resolution_m;
  local.nx = grid.nx;
  local.ny = grid.ny;
  local.height_m = grid.height_m;
  local.ground_support = grid.ground_support;
  return local;
}

Status ReplayedMission::rebuild(const store::StoreContents& contents, const SylvaConfig& config,
                                bool reconstruct_all) {
  const MethodConfig& m = config.method;
  // Poses: the newest pose graph, then the payload poses after its last keyframe.
  const std::uint64_t version =
      contents.pose_graph ? std::max<std::uint64_t>(contents.pose_graph->version, 1) : 1;
  std::vector<StampedPose> keyframes = stored_keyframes(contents, /*use_graph=*/true);
  poses_ = PoseGraphView(version, std::move(keyframes));

  TreeManagerCapacity capacity;
  capacity.max_trees = m.tree_manager.max_trees;
  capacity.max_clusters = m.tree_manager.max_clusters;
  capacity.max_cluster_points = m.tree_manager.max_cluster_points;
  if (auto s = trees_.configure(m.tree_manager, m.reconstruction, m.payload.range_crop_m, capacity);
      !s)
    return s;
  if (auto s = terrain_.configure(m.global_terrain, 512LL << 20); !s) return s;
  results_.clear();
  payloads_ = 0;
  clusters_rejected_ = 0;
  // Association in append order, each payload's clusters posed as the live mission posed them
  // (its stored pose; the clusters already in keep theirs until the realignment below): the
  // same trees form as in the live Tree Manager, up to its intermediate realignments.
  auto associated = associate_stored_clusters(contents, trees_);
  if (!associated) return std::move(associated).error();
  payloads_ = associated->payloads;
  clusters_rejected_ = associated->rejected;
  // Then every cluster under the newest pose graph: re-posed, re-associated, duplicates merged.
  trees_.realign(poses_);
  for (const store::PayloadRecord& p : contents.payloads) {
    if (auto local = stored_terrain(p.terrain)) {
      if (auto s = terrain_.add_local(p.stamp_ns, std::move(*local), poses_); !s) return s;
    }
  }

  // Reconstruction, as Mission::reconstruct_tree does it (same fitter seeds).
  StemCapacity stem_capacity;
  auto fitter = make_circle_fitter(m.reconstruction.fitter, m.rht, stem_capacity.max_slice_points);
  StemReconstructor reconstructor(m.reconstruction, m.segmentation, stem_capacity);
  FixedVector<Point3d> scratch(1'000'000);
  results_.resize(trees_.trees().size());
  curves_.configure(stem_capacity.max_slices, trees_.trees().size(), trees_.trees().size());
  const auto reconstruct_pending = [&] {
    for (const TreeRecord& t : trees_.trees()) {
      if (!t.alive || t.reconstructed) continue;
      if (!reconstruct_all && !trees_.needs_reconstruction(t.id, poses_)) continue;
      std::vector<std::vector<Point3f>> clusters;
      trees_.for_each_cluster(t.id, [&](std::uint32_t cluster, StampNs, std::uint32_t count) {
        if (count > scratch.capacity()) return;
        const Point3d shift = m.reconstruction.align_clusters_on_axis
                                  ? trees_.cluster_alignment_shift(cluster)
                                  : Point3d{};
        if (!trees_.cluster_points_map(cluster, poses_, scratch, shift)) return;
        std::vector<Point3f> points;
        points.reserve(scratch.size());
        for (const Point3d& p : scratch) {
          points.push_back(
              {static_cast<float>(p.x_m), static_cast<float>(p.y_m), static_cast<float>(p.z_m)});
        }
        clusters.push_back(std::move(points));
      });
      std::vector<std::span<const Point3f>> spans(clusters.begin(), clusters.end());
      fitter->reseed(m.rht.seed * 1'000'003ULL + t.id);
      const TerrainRef terrain{&terrain_.grid(), 0.0};
      const Status status = reconstructor.reconstruct(spans, terrain, *fitter);
      trees_.mark_reconstructed(t.id, poses_.version());
      TreeResult& r = results_[t.id];
      r.coverage_deg = trees_.coverage(t.id, poses_).angle_rad * 180.0 / std::numbers::pi;
      r.reconstructed = static_cast<bool>(status);
      if (status) {
        r.traits = reconstructor.traits();
        r.curve = curves_.store(t.id, reconstructor.curve());
      }
    }
  };
  reconstruct_pending();
  // As Mission::finish(): stems that coincide once fitted merge, and are fitted again.
  std::vector<FittedStem> stems;
  for (int round = 0; round < kMaxFinalStemMergeRounds; ++round) {
    stems.assign(trees_.trees().size(), FittedStem{});
    for (const TreeRecord& t : trees_.trees()) stems[t.id] = fitted_stem(t, results_[t.id]);
    if (trees_.merge_coinciding_stems(stems) == 0) break;
    for (const TreeRecord& t : trees_.trees()) {
      if (!t.alive) results_[t.id].reconstructed = false;
    }
    reconstruct_pending();
  }
  return {};
}

Status ReplayedMission::rebuild_from(const std::string& store_directory,
                                     const SylvaConfig& config) {
  if (!std::filesystem::exists(store_directory + "/trees.sqlite")) {
    return fail(ErrorCode::kNotFound,
                store_directory + "/trees.sqlite: no tree store here (sylva process --store)");
  }
  auto store = store::TreeStore::open(store_directory);
  if (!store) return std::move(store).error();
  auto contents = (*store)->load();
  if (!contents) return std::move(contents).error();
  bool reconstruct_all = false;
  auto all = (*store)->meta("reconstruct_all");
  if (!all) return std::move(all).error();
  if (*all) reconstruct_all = **all == "1";
  auto offset = (*store)->meta("output_offset_m");
  if (!offset) return std::move(offset).error();
  if (*offset) {
    std::istringstream in(**offset);
    Point3d o;
    if (!(in >> o.x_m >> o.y_m >> o.z_m)) {
      return fail(ErrorCode::kParse, (*store)->path() +
                                         ": meta 'output_offset_m': expected "
                                         "three numbers, found \"" +
                                         **offset + "\"");
    }
    output_offset_m_ = o;
  }
  return rebuild(*contents, config, reconstruct_all);
}

}  // namespace sylva
