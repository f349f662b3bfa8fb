// Parameters of the method (Freißmuth et al., IROS 2024), one plain struct per stage.
//
// Every member carries its unit in its name and the paper's value as default; where the paper is
// silent the published code's value is used and the comment says so. config/sylva.toml holds the
// same values; the loader (rt/pipeline/config_loader.cpp) fills these from it, strictly.
#pragma once

#include <array>
#include <cstdint>
#include <numbers>

namespace sylva {

/// How the accumulator decides that a payload is complete.
enum class PayloadCut : std::uint8_t { kPath, kTime };

/// Not in the paper: each scan of a payload matched point-to-plane against the scans before it,
/// so the odometry's drift inside a payload does not smear the stems (core/mapping/
/// scan_registration.hpp). max_iterations = 0 places the scans with the odometry alone, as the
/// paper does.
struct PayloadRegistrationConfig {
  std::int32_t max_iterations = 8;  ///< Gauss-Newton steps per scan; 0 turns registration off
  double map_voxel_m = 0.15;        ///< voxel of the payload's plane map
  double max_range_m = 12.0;  ///< points farther from the sensor are neither matched nor mapped
  std::uint32_t max_source_points = 1500;         ///< points of a scan matched against the map
  std::uint32_t max_map_points_per_scan = 20000;  ///< points of a scan put into the map
  std::uint32_t map_max_voxels = 262'144;         ///< hash grid capacity (power of two)
  std::int32_t min_voxel_points = 6;              ///< points a voxel needs before its plane is used
  double max_flatness = 0.3;    ///< smallest / middle covariance eigenvalue of a plane
  double min_planarity = 0.05;  ///< middle / largest eigenvalue: one laser ring's line is no plane
  double min_constraint_ratio = 0.01;  ///< weaker directions of a match keep their value
  double max_match_distance_m = 0.12;  ///< a point farther from every voxel mean is not matched
  double kernel_m = 0.02;              ///< Geman-McClure scale of the point-to-plane distance
  std::int32_t min_matches = 150;  ///< fewer matched planes: the scan keeps the previous correction
  double max_step_m = 0.05;  ///< a scan's change of correction may move it by at most this (sensor
                             ///< + rotation at max_range_m)
};

/// Sec. III-A, local mapping.
struct PayloadConfig {
  PayloadCut cut = PayloadCut::kPath;
  double path_length_m = 20.0;  ///< trajectory length integrated into one payload
  double duration_s = 19.8;     ///< used when cut == kTime (the paper's mean payload time)
  double voxel_size_m = 0.01;   ///< 1 cm voxel filter
  double range_crop_m = 20.0;   ///< r_pl: points farther from the sensor are removed
  double min_range_m = 0.5;     ///< not in the paper: drops returns from the carrier itself
  std::uint32_t max_points = 6'000'000;  ///< capacity of one payload after voxelisation
  /// Voxel filter entries per max_points (not in the paper): the filter folds each scan into the
  /// voxels it holds, and near its capacity a voxel in two unmerged runs takes two entries.
  double voxel_buffer_ratio = 1.5;
  PayloadRegistrationConfig registration;  ///< [registration]: not in the paper
};

/// Sec. III-B, Cloth Simulation Filter (Zhang et al. 2016; their defaults).
struct TerrainConfig {
  double cloth_resolution_m = 0.5;  ///< published code: 1.0
  std::int32_t rigidness = 3;       ///< 1 steep, 2 relief, 3 flat (CSF paper)
  double time_step_s = 0.65;
  double class_threshold_m = 0.5;
  std::int32_t iterations = 500;
  bool slope_smoothing = true;                ///< published code: off
  std::uint32_t max_cloth_cells = 4'000'000;  ///< guard against huge bounding boxes
  double grid_resolution_m = 0.25;  ///< resolution of the local terrain grid kept per payload
};

/// What score picks the best of the three band cylinders (Eq. 1 or the published code's).
enum class FitnessScore : std::uint8_t { kPaperEq1, kPublishedSurfaceShare };

/// Sec. III-C, Voronoi-inspired segmentation. Bands from the published code.
struct SegmentationConfig {
  std::array<double, 3> band_low_m = {0.5, 2.0, 4.0};
  std::array<double, 3> band_high_m = {1.5, 3.0, 5.0};
  double dbscan_eps_m = 0.1;             ///< paper silent; published code 0.7 on 5 cm voxels
  std::int32_t dbscan_min_points = 20;   ///< published code
  std::int32_t min_cluster_points = 50;  ///< published code
  double cylinder_slice_thickness_m = 0.2;
  double min_radius_m =
      0.025;  ///< published code 0.05 (DBH >= 10 cm); we keep saplings out below 5 cm DBH
  double max_radius_m = 1.0;
  double max_tilt_deg = 20.0;
  /// Not in the paper (0 = off, its behaviour; docs/SEGMENTATION.md "Arc support"): each of a
  /// band cylinder's two circles must trace an unbroken arc at least this wide through the
  /// slice's points (widest_arc_deg, core/algo/circle_common.hpp), so that a circle through two
  /// saplings or a sapling and a twig is no stem.
  double min_arc_deg = 90.0;
  FitnessScore fitness = FitnessScore::kPaperEq1;
  double min_fitness = 1.5;   ///< Eq. 1 ratio N(1.2 r)/N(0.5 r) must exceed this
  double nms_radius_m = 1.0;  ///< published code: NMS in a 1 m XY ball
  /// Not in the paper (1 = its behaviour): a candidate survives only when candidates of at least
  /// this many different bands agree on its axis. Shrubs, stubs and branches show in one band; a
  /// stem of an inventory tree in all three (docs/SEGMENTATION.md, "Band support").
  std::int32_t min_supporting_bands = 2;
  /// Candidates of two bands support each other when their axes are closer than this (or their
  /// mean radius) at the height between the bands. Not in the paper.
  double band_support_min_distance_m = 0.1;
  double assignment_max_distance_m = 5.0;
  /// Capacity of one height band: DBSCAN and the band buffers are sized by it (about 100 bytes
  /// per point), not by the payload, because a band is a 1 m slice of it (2-3 % on the simulated
  /// plots). A larger band is thinned evenly to this many points, and the points left out are
  /// counted and warned about. Not in the paper.
  std::uint32_t max_band_points = 1'000'000;
  /// Not in the paper (1 = every band point, its behaviour): DBSCAN and the band cylinders take
  /// every band_point_stride-th point of a band (payload order, which is voxel-key order); the
  /// counts dbscan_min_points and min_cluster_points are for full density and are divided by
  /// the stride. The Voronoi assignment, the axis points and the clusters keep every point.
  std::int32_t band_point_stride = 1;
};

/// Sec. III-E, the Randomized Hough Transform.
struct RhtConfig {
  std::int32_t iterations = 500;        ///< triplets sampled per circle
  double vote_sphere_radius_m = 0.02;   ///< radius of the densest sphere in (cx, cy, r) space
  std::int32_t density_neighbours = 5;  ///< k for the density weight of a point
  std::uint64_t seed = 1;
};

/// Which robust circle fitter the reconstruction uses (Table 4 ablation). Not named CircleFitter:
/// that is the fitter interface in core/algo/circle_fit.hpp, and both are in namespace sylva.
enum class CircleFitterKind : std::uint8_t { kRht, kRansacDensity, kRansac, kHough };

/// Sec. III-D/E, coverage criteria and stem reconstruction.
struct ReconstructionConfig {
  double coverage_distance_m = 10.0;             ///< d_min^reco
  double coverage_angle_rad = std::numbers::pi;  ///< alpha_min^reco
  double slice_spacing_m = 1.0;                  ///< published code
  double slice_thickness_m = 0.3;                ///< published code
  double first_slice_height_m = 0.3;
  double max_centre_step_m = 0.1;  ///< per slice (published code)
  /// Smallest radius as a fraction of the previous slice's. The published code's 0.9 stops the
  /// stack where a stem tapers faster than 10 % per slice: a stem narrowing to its tip at height H
  /// shrinks by (H - h - 1) / (H - h) per metre, below 0.9 in its last 10 m, and broad-leaf
  /// stems taper that fast in the crown. 0.8 follows them to 5 m below the tip
  /// (docs/RESULTS_LOG.md, "A wider radius window").
  double radius_window_low = 0.8;
  double radius_window_high = 1.05;
  std::int32_t max_slice_failures = 5;
  double dbh_height_m = 1.3;
  /// Not in the paper: trees whose DBH estimate (the reconstructed DBH, or twice the mean
  /// segmentation radius for a tree without one) is below this are counted but not listed:
  /// the caliper limit of an inventory (10 cm) less 2 cm of measurement margin. Saplings and
  /// regeneration are stems too, but no forester lists them. 0 lists every tree.
  double min_listed_dbh_m = 0.08;
  /// Not in the paper: a reconstructed tree whose DBH estimate (as the caliper limit's) is below
  /// sapling_max_dbh_m and whose stem stack ends below sapling_max_stem_height_m above the
  /// terrain is counted but not listed. The understorey's saplings (1 to 5 cm, at most ~6 m
  /// tall) read 8 to 16 cm where the odometry's drift inside a payload smears them, and their
  /// stacks end at their tops; an inventory tree's stack usually climbs above 5 m. A thicker stub
  /// stays listed. It costs recall: a few thin true trees with short stacks go too
  /// (docs/RESULTS_LOG.md, "The sapling rule"). 0 for either disables the rule. Off by default
  /// since the scans of a payload are registered ([registration]): saplings no longer smear
  /// past the caliper limit, and the rule then took more true trees than it saved precision
  /// (RESULTS_LOG.md, "Registering the scans of a payload"); 5.0 turns it on.
  double sapling_max_stem_height_m = 0.0;
  double sapling_max_dbh_m = 0.20;
  /// Not in the paper: a tree whose DBH estimate is below sapling_max_dbh_m is listed only when
  /// its clusters' segmentation cylinders (twice their mean radius) reach min_listed_dbh_m too.
  /// On the simulated plots 10 of the 17 false detections without this rule were saplings (1 to
  /// 5 cm) reading 6.4 to 7.6 cm in their segmentation cylinders but 8 to 10 cm in their
  /// reconstruction (probably the merged breast-height slice of several payloads' clusters,
  /// whose circle centres a 2 cm stem does not pin down), while no true tree's cylinders read
  /// below 8.4 cm (docs/RESULTS_LOG.md, "Both estimates must reach the caliper limit"). A
  /// thicker estimate is listed on its own: a thick stem's cylinder may miss. false: the
  /// reconstructed DBH alone decides (so does sapling_max_dbh_m = 0).
  bool caliper_reads_cylinders = true;
  /// Not in the paper: in a mission of at least this many payloads, a tree needs clusters from
  /// this many of them to be listed (it is counted, not listed, until then). A payload covers
  /// 20 m of path and sees 20 m around it, so a stem in the plot is seen by several; what one
  /// payload alone saw is mostly a circle fitted near a sapling (docs/RESULTS_LOG.md, "Trees
  /// seen by one payload"). A single-payload mission (a static scan) lists every tree. 1 lists
  /// every tree (the paper).
  std::int32_t min_listed_payloads = 2;
  CircleFitterKind fitter = CircleFitterKind::kRht;
  double canopy_min_height_m = 2.0;             ///< above the global terrain
  double canopy_axis_distance_diameters = 2.0;  ///< farther than this many diameters from the axis
  // Not in the paper (docs/STEMS.md): guards of the slice tracking.
  /// The trimmed least-squares circle may move this far from the robust fitter's (at least this,
  /// else refine_max_drift_fraction of the radius); beyond, the robust circle stands.
  double refine_max_drift_m = 0.02;
  double refine_max_drift_fraction = 0.15;
  /// The window of the initial slices around a segmentation prior: centre within this reach (or
  /// one prior radius when larger), radius within these factors of the prior's.
  double prior_min_reach_m = 0.2;
  double prior_radius_low = 0.5;
  double prior_radius_high = 2.0;
  /// Circles farther than this from the stem's axis line (at least this, else
  /// axis_tolerance_fraction of their radius) are dropped: tracking that followed a branch.
  double axis_tolerance_min_m = 0.06;
  double axis_tolerance_fraction = 0.4;
  /// A cluster's circle in a slice stands only when the cluster's points there span at least
  /// this share of the circle's diameter (an opaque stem shows the sensor its whole width; a
  /// circle much wider than its points is an extrapolation). 0 = off (the paper has no such test).
  double min_silhouette_fraction = 0.6;
  /// A cluster's circle in a slice stands only when it traces an unbroken arc at least this wide
  /// through the cluster's points there (widest_arc_deg). 0 = off (the paper has no such test).
  double min_arc_deg = 90.0;
  /// Not in the paper: before the slices are cut, each cluster moves in XY so that its axis
  /// point (its payload's breast-height circle) lies on its tree's mean axis point. Payloads the
  /// pose graph places decimetres apart then meet in the slice windows, which are cut on the raw
  /// map positions (the paper aligns clusters on their circle centres per slice only, after the
  /// window has kept or lost their points).
  bool align_clusters_on_axis = true;
  /// Slice tracking follows the stem's lean: each window is centred on the last circle moved
  /// along the axis of the circles below, and each slice's points are taken perpendicular to that
  /// axis. Slopes are clamped to this lean. 0 = off: windows around the last circle, horizontal
  /// slices (the paper).
  double max_lean_deg = 20.0;
  /// Capacities (not in the paper). The points of one tree's clusters the reconstruction takes
  /// (in the map frame, 12 B each); a cluster that does not fit is left out and counted.
  std::uint32_t max_tree_points = 3'000'000;
  /// Trees whose stem curves have room from the start (4 KiB each, a slot per tree attempted);
  /// more still get theirs.
  std::uint32_t reserved_curve_trees = 2048;
};

/// Sec. III-D, the Tree Manager.
struct TreeManagerConfig {
  /// A cluster joins a tree whose axis is this close at DBH height (or closer than the sum of
  /// their radii). Not in the paper; 0.75 m is half the closest spacing of the simulated plots:
  /// a payload that sees a stem from one side at long range places its axis up to ~0.7 m off
  /// (0.5 m left such clusters as duplicate trees: precision 0.42 -> 0.54 on `mixed`, seed 1).
  double association_radius_m = 0.75;
  /// Not in the paper: a cluster joins only a tree whose mean segmentation radius is within this
  /// factor of its own. A sapling or twig a metre from a stem (radius 3 cm against 20 cm) would
  /// otherwise join the stem's tree, pull its mean axis by decimetres, and make its payload look
  /// as if it saw the tree and a duplicate apart. The same gate holds for the merge of two trees
  /// after a realignment (a sapling's tree the loop closure brings beside a stem's stays apart).
  /// 0 = any radius (the paper).
  double association_max_radius_ratio = 2.5;
  double merge_distance_m = 0.5;  ///< two trees closer than this (or overlapping) merge
  /// Not in the paper: two reconstructed trees whose breast-height circles lie within
  /// association_radius_m and whose DBH differ by at most this fraction of the larger, with no
  /// payload that saw both, are one tree seen by payloads the pose graph places decimetres apart
  /// (TreeManager::merge_coinciding_stems). 0 turns it off.
  double stem_merge_dbh_tolerance_fraction = 0.2;
  double cluster_quantum_m = 0.001;  ///< clusters stored as int16 offsets of this step
  std::uint32_t max_trees = 20'000;
  std::uint32_t max_clusters = 200'000;
  /// Capacity of the stored cluster points, 6 bytes each (int16 offsets); what a mission keeps
  /// grows with its length: 32 M points after the 440 s `deciduous` walk, 37.5 M after the 922 s
  /// `hectare` walk (seed 1).
  std::uint32_t max_cluster_points = 40'000'000;
  double realign_min_shift_m = 0.005;  ///< re-pose clusters only when a keyframe moved this much
  /// Not in the paper: a reconstructed tree whose clusters all moved alike, within this much of
  /// each other, keeps its result, moved (a rigid follow, daemon only; see TreeManager::realign).
  /// Compared are the shifts of the axis points and of points 10 m above them along the map's
  /// vertical; with reconstruction.align_clusters_on_axis only what the alignment leaves (the
  /// vertical shifts, and the upper points' shifts relative to their axis points). Each follow
  /// may leave up to half this of error; after four in a row the tree is rebuilt.
  double rigid_follow_tolerance_m = 0.02;
};

/// Sec. III-D, the global terrain model.
struct GlobalTerrainConfig {
  double grid_resolution_m = 0.25;
  std::uint32_t max_cells = 16'000'000;
  /// Local terrains (one per payload) the blend keeps room for from the start, each of the
  /// cloth's size: about 1 h of walking at 20 m per payload. A longer mission still keeps every
  /// one; its storage then grows (counted as steady-state allocations).
  std::uint32_t max_local_terrains = 256;
  /// Factor on the Eq. 2 weight of a local node without ground points under it (the cloth only
  /// bridges a gap there). The paper weights every node alike, i.e. 1.
  double unsupported_node_weight = 0.01;
};

/// Everything the method needs, by stage.
struct MethodConfig {
  PayloadConfig payload;
  TerrainConfig terrain;
  SegmentationConfig segmentation;
  RhtConfig rht;
  ReconstructionConfig reconstruction;
  TreeManagerConfig tree_manager;
  GlobalTerrainConfig global_terrain;
};

}  // namespace sylva
