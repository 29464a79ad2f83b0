#include "adpro/registration/registration.h"

#include <algorithm>
#include <chrono>

#include <spdlog/spdlog.h>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "adpro/cloud/subsample.h"
#include "adpro/cloud/voxel_grid.h"
#include "elapsed_ms.h"
#include "parallel_for.h"

namespace adpro {
namespace {

using Clock = std::chrono::steady_clock;
using internal::MsSince;

// Relative size of the second principal axis below which a cloud counts as a line (or a
// point): FGR and point-to-plane ICP have no unique answer for such input.
constexpr double kLineRatio = 1e-4;

Status CheckGeometry(const PointCloud& cloud, const char* field) {
  const Eigen::Vector3d lambda = PrincipalVariances(cloud);  // ascending
  if (!(lambda[2] > 0.0)) {
    return FailedPrecondition(std::string(field) + ": all " + std::to_string(cloud.size()) +
                              " points coincide; there is nothing to register");
  }
  if (std::sqrt(lambda[1]) < kLineRatio * std::sqrt(lambda[2])) {
    return FailedPrecondition(std::string(field) +
                              ": all points lie on a line; the rotation about it is undetermined");
  }
  return Status::Ok();
}

// FNV-1a over bytes, then mixed with further words: stable within a process, cheap.
struct KeyHasher {
  std::uint64_t h = 1469598103934665603ull;
  void Bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= p[i];
      h *= 1099511628211ull;
    }
  }
  template <typename T>
  void Value(const T& v) {
    Bytes(&v, sizeof(T));
  }
};

std::uint64_t FeatureKey(const PointCloud& prepared, const FeatureOptions& f) {
  KeyHasher k;
  const std::size_t n = prepared.size();
  k.Value(n);
  if (n > 0) k.Bytes(prepared.points.data(), n * sizeof(Eigen::Vector3f));
  k.Value(f.normal_radius_m);
  k.Value(f.feature_radius_m);
  k.Value(f.max_feature_neighbors);
  k.Value(f.smoothing_radius_m);
  k.Value(f.descriptors);  // an entry without descriptors must never serve a matching
  return k.h;
}

std::shared_ptr<const CloudFeatures> CachedFeatures(const PointCloud& prepared, const FeatureOptions& options,
                                                    FeatureCache* cache, std::uint64_t* key) {
  if (cache == nullptr) return nullptr;
  *key = FeatureKey(prepared, options);
  return cache->Find(*key);
}

StatusOr<std::shared_ptr<const CloudFeatures>> ComputeAndCache(const PointCloud& prepared, const CloudScale& scale,
                                                               const FeatureOptions& options, FeatureCache* cache,
                                                               std::uint64_t key) {
  auto computed = ComputeFeatures(prepared, options, &scale);
  if (!computed.ok()) return computed.status();
  auto shared = std::make_shared<const CloudFeatures>(std::move(computed).value());
  if (cache != nullptr) cache->Insert(key, shared);
  return shared;
}


struct PairFeatures {
  std::shared_ptr<const CloudFeatures> source;
  std::shared_ptr<const CloudFeatures> target;
  int threads = 1;  // resolved from options.features.threads
};

Status Prefix(const Status& s, const char* field) {
  return Status(s.code(), std::string(field) + ": " + s.message());
}

}  // namespace

Status RegistrationOptions::Validate() const {
  if (!(voxel_size_m >= 0.0) || !std::isfinite(voxel_size_m)) {
    return InvalidArgument("registration: voxel_size_m must be >= 0 (0 = off)");
  }
  if (num_points != 0 && num_points < limits.min_points) {
    return InvalidArgument("registration: num_points must be 0 (all) or >= " + std::to_string(limits.min_points));
  }
  if (Status s = limits.Validate(); !s.ok()) return s;
  if (Status s = features.Validate(); !s.ok()) return s;
  if (Status s = fgr.Validate(); !s.ok()) return s;
  if (max_attempts < 1 || max_attempts > 16) return InvalidArgument("registration: max_attempts must be in [1, 16]");
  if (!(retry_below_fitness >= 0.0 && retry_below_fitness <= 1.0)) {
    return InvalidArgument("registration: retry_below_fitness must be in [0, 1]");
  }
  if (!(retry_min_gain >= 0.0 && retry_min_gain < 1.0)) {
    return InvalidArgument("registration: retry_min_gain must be in [0, 1)");
  }
  if (Status s = hypotheses.Validate(); !s.ok()) return s;
  if (screen_points < 16 || screen_outer_iterations < 1) {
    return InvalidArgument("registration: screen_points must be >= 16 and screen_outer_iterations >= 1");
  }
  if (refine) {
    if (Status s = refinement.Validate(); !s.ok()) return s;
  }
  return Status::Ok();
}

StatusOr<PointCloud> PreprocessCloud(const PointCloud& cloud, const RegistrationOptions& options,
                                     std::uint64_t seed) {
  PointCloud prepared = cloud;
  if (options.voxel_size_m > 0.0) {
    auto voxelized = VoxelDownsample(cloud, options.voxel_size_m);
    if (!voxelized.ok()) return voxelized.status();
    prepared = std::move(voxelized).value();
  }
  if (options.num_points > 0) prepared = RandomSubsample(prepared, options.num_points, seed);
  return prepared;
}

namespace {

// Both clouds' features as RegisterClouds computes them: validation, preprocessing, the
// shared radii, then the features (from `cache` when it holds them). Fills `result`'s
// point counts, radii, cache flags and time_ms.features.
StatusOr<PairFeatures> ComputePairFeatures(const PointCloud& source, const PointCloud& target,
                                           const RegistrationOptions& options, FeatureCache* cache,
                                           RegistrationResult* out) {
  if (Status s = options.Validate(); !s.ok()) return s;
  if (Status s = ValidateCloud(source, options.limits, "source"); !s.ok()) return s;
  if (Status s = ValidateCloud(target, options.limits, "target"); !s.ok()) return s;
  if (Status s = CheckGeometry(source, "source"); !s.ok()) return s;
  if (Status s = CheckGeometry(target, "target"); !s.ok()) return s;

  const auto start = Clock::now();
  RegistrationResult& result = *out;

  // Preprocessing. The two clouds draw from different streams of the same seed.
  auto source_prepared = PreprocessCloud(source, options, options.seed);
  if (!source_prepared.ok()) return Prefix(source_prepared.status(), "source");
  auto target_prepared = PreprocessCloud(target, options, options.seed ^ 0x9E3779B97F4A7C15ull);
  if (!target_prepared.ok()) return Prefix(target_prepared.status(), "target");
  for (const auto* c : {&*source_prepared, &*target_prepared}) {
    if (c->size() < options.limits.min_points) {
      return FailedPrecondition(std::string(c == &*source_prepared ? "source" : "target") + ": " +
                                std::to_string(c->size()) + " points after the voxel grid, need " +
                                std::to_string(options.limits.min_points));
    }
  }
  result.source_points = source_prepared->size();
  result.target_points = target_prepared->size();

  // Shared radii: from the sparser of the two clouds, unless given.
  FeatureOptions feature_options = options.features;
  const auto scale_start = Clock::now();
  const CloudScale source_scale = EstimateCloudScale(*source_prepared);
  const CloudScale target_scale = EstimateCloudScale(*target_prepared);
  spdlog::debug("registration: preprocessing {:.1f} ms, both clouds' point spacing {:.1f} ms",
                std::chrono::duration<double, std::milli>(scale_start - start).count(), MsSince(scale_start));
  if (feature_options.normal_radius_m == 0.0 || feature_options.feature_radius_m == 0.0 ||
      feature_options.smoothing_radius_m == 0.0) {
    const double voxel = std::max(source_scale.voxel_equivalent_m(), target_scale.voxel_equivalent_m());
    if (!(voxel > 0.0)) return FailedPrecondition("registration: zero point spacing; no radius can be derived");
    if (feature_options.normal_radius_m == 0.0) {
      feature_options.normal_radius_m = feature_options.normal_radius_voxels * voxel;
    }
    if (feature_options.feature_radius_m == 0.0) {
      feature_options.feature_radius_m = feature_options.feature_radius_voxels * voxel;
    }
    if (feature_options.smoothing_radius_m == 0.0) {
      feature_options.smoothing_radius_m = feature_options.smoothing_radius_voxels * voxel;
    }
  }
  result.normal_radius_m = feature_options.normal_radius_m;
  result.feature_radius_m = feature_options.feature_radius_m;

  // Features of both clouds. When both must be computed and are of similar size, each gets
  // half the threads and they run side by side: their serial parts (grid, normal
  // orientation) then overlap. A small cloud beside a large one (a held object of ~900
  // points against a 4096-point scene) would leave its thread idle for most of the large
  // one's time, so then each gets all the threads in turn.
  std::uint64_t source_key = 0, target_key = 0;
  StatusOr<std::shared_ptr<const CloudFeatures>> source_features =
      CachedFeatures(*source_prepared, feature_options, cache, &source_key);
  StatusOr<std::shared_ptr<const CloudFeatures>> target_features =
      CachedFeatures(*target_prepared, feature_options, cache, &target_key);
  result.source_features_cached = *source_features != nullptr;
  result.target_features_cached = *target_features != nullptr;
  const int threads = internal::ResolveThreadCount(feature_options.threads);
  const std::size_t smaller = std::min(source_prepared->size(), target_prepared->size());
  const std::size_t larger = std::max(source_prepared->size(), target_prepared->size());
  const bool similar_sizes = 2 * smaller >= larger;
  if (!result.source_features_cached && !result.target_features_cached && threads >= 2 && similar_sizes) {
    FeatureOptions source_half = feature_options, target_half = feature_options;
    source_half.threads = threads / 2;
    target_half.threads = threads - threads / 2;
    internal::RunSideBySide(
        [&] { source_features = ComputeAndCache(*source_prepared, source_scale, source_half, cache, source_key); },
        [&] { target_features = ComputeAndCache(*target_prepared, target_scale, target_half, cache, target_key); });
  } else {
    if (!result.source_features_cached) {
      source_features = ComputeAndCache(*source_prepared, source_scale, feature_options, cache, source_key);
    }
    if (!result.target_features_cached && source_features.ok()) {
      target_features = ComputeAndCache(*target_prepared, target_scale, feature_options, cache, target_key);
    }
  }
  if (!source_features.ok()) return Prefix(source_features.status(), "source");
  if (!target_features.ok()) return Prefix(target_features.status(), "target");
  result.time_ms.features = MsSince(start);
  return PairFeatures{*source_features, *target_features, threads};
}

}  // namespace

StatusOr<RegistrationResult> RegisterClouds(const PointCloud& source, const PointCloud& target,
                                            const RegistrationOptions& options, FeatureCache* cache) {
  const auto start = Clock::now();
  if (!options.features.descriptors) {
    return InvalidArgument("registration: features.descriptors is off, and RegisterClouds matches descriptors "
                           "(RefineRegistration needs none)");
  }
  RegistrationResult result;
  StatusOr<PairFeatures> pair = ComputePairFeatures(source, target, options, cache, &result);
  if (!pair.ok()) return pair.status();
  const int threads = pair->threads;

  const CloudFeatures& sf = *pair->source;
  const CloudFeatures& tf = *pair->target;
  // FGR's matching and tuple test, then its optimization. When too few matches survive the
  // tuple test, the mutual matches can still hold a compatible group that the tuple test's
  // random triples missed (with 5% of them true, 1000 triples hold almost no all-true one),
  // so with refinement and retries on, the compatible hypotheses are tried without FGR's
  // answer instead of failing.
  const auto matching_start = Clock::now();
  std::vector<Correspondence> mutual_matches = MutualFeatureMatches(sf, tf, options.fgr.threads);
  spdlog::debug("fgr: {} mutual matches in {:.1f} ms", mutual_matches.size(), MsSince(matching_start));
  // The refinement's search structures need only the target's features: with a thread to
  // spare they are built beside the (serial) tuple test, and their time counts as matching.
  std::optional<RefinementTarget> target_search;
  std::vector<Correspondence> used;
  if (options.refine && threads >= 2) {
    internal::RunSideBySide([&] { used = FgrTupleTest(mutual_matches, sf, tf, options.fgr); },
                            [&] { target_search.emplace(tf); });
  } else {
    used = FgrTupleTest(mutual_matches, sf, tf, options.fgr);
  }
  result.time_ms.matching = MsSince(matching_start);
  const bool fgr_matched = used.size() >= static_cast<std::size_t>(options.fgr.min_correspondences);
  StatusOr<FgrResult> fgr =
      fgr_matched ? OptimizeFgr(sf.cloud, tf.cloud, used, options.fgr)
                  : StatusOr<FgrResult>(TooFewCorrespondences(mutual_matches.size(), used.size(), options.fgr));
  const bool rescue = !fgr.ok() && fgr.status().code() == StatusCode::kFailedPrecondition && options.refine &&
                      options.retry_when_fgr_fails && options.max_attempts > 1;
  if (!fgr.ok() && !rescue) return fgr.status();
  if (fgr.ok()) {
    result.fgr = std::move(fgr).value();
    result.fgr.mutual_matches = mutual_matches.size();
    result.fgr.matching_ms = result.time_ms.matching;
    result.time_ms.fgr = result.fgr.optimization_ms;
    result.target_T_source = result.fgr.target_T_source;
    result.coarse_target_T_source = result.fgr.target_T_source;
    result.attempts = 1;
    result.answer_attempt = 1;
  } else {
    result.fgr.mutual_matches = mutual_matches.size();
    result.fgr.correspondences = used.size();
    result.fgr.matching_ms = result.time_ms.matching;
  }

  const auto refine_start = Clock::now();
  if (options.refine) {
    if (!target_search) target_search.emplace(tf);
    const RefinementTarget& shared_target = *target_search;  // shared by every refinement below
    StatusOr<RefineResult> refined = fgr.ok() ? RefineAlignment(sf, shared_target, result.fgr.target_T_source,
                                                                options.refinement)
                                              : StatusOr<RefineResult>(fgr.status());
    const Status first_error = refined.ok() ? Status::Ok() : refined.status();
    bool have = refined.ok();
    if (have) {
      result.refinement = *refined;
      result.fgr_refined_fitness = refined->fitness;
    }
    // FGR takes the largest consistent group of correspondences, which on near-symmetric
    // input can be a wrong one (a 180 degree flip); when its answer explains little of the
    // source (or there is none), try the distinct alternatives the compatible matches
    // support, and take the best of them if it fits clearly better than FGR's.
    if (!have || result.refinement.fitness < options.retry_below_fitness) {
      CompatibleHypothesesOptions hypotheses = options.hypotheses;
      // FGR's answer, when there is one, is the first attempt.
      hypotheses.max_hypotheses = fgr.ok() ? options.max_attempts - 1 : options.max_attempts;
      hypotheses.threads = threads;
      // Each alternative is first refined cheaply (screen_points, screen_outer_iterations);
      // only the best of them gets the full refinement, from where the screening left it.
      RefineOptions screening = options.refinement;
      screening.max_points = options.screen_points;
      screening.outer_iterations = options.screen_outer_iterations;
      const Eigen::Matrix4d& fgr_answer = have ? result.refinement.target_T_source : result.fgr.target_T_source;
      const std::vector<AlignmentHypothesis> alternatives =
          options.max_attempts > 1
              ? CompatibleHypotheses(sf, tf, mutual_matches, hypotheses, fgr.ok() ? &fgr_answer : nullptr,
                                     &shared_target.tree())
              : std::vector<AlignmentHypothesis>{};
      // The screenings are independent (single-threaded Ceres each), so they share the threads.
      std::vector<std::optional<StatusOr<RefineResult>>> screened(alternatives.size());
      internal::ParallelFor(alternatives.size(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k) {
          screened[k] = RefineAlignment(sf, shared_target, alternatives[k].target_T_source, screening);
        }
      }, /*block=*/1);
      std::optional<RefineResult> best_alternative;
      Eigen::Matrix4d best_alternative_start = Eigen::Matrix4d::Identity();
      int best_alternative_attempt = 0;
      for (std::size_t k = 0; k < alternatives.size(); ++k) {
        ++result.attempts;
        const StatusOr<RefineResult>& r = *screened[k];
        if (r.ok() && (!best_alternative || r->fitness > best_alternative->fitness)) {
          best_alternative = *r;
          best_alternative_start = alternatives[k].target_T_source;
          best_alternative_attempt = result.attempts;
        }
      }
      if (best_alternative) {
        auto full = RefineAlignment(sf, shared_target, best_alternative->target_T_source, options.refinement);
        if (full.ok()) {
          best_alternative = *full;
        } else {
          best_alternative.reset();
        }
      }
      // The best alternative must beat FGR's answer (or, without one, nothing) by a margin
      // (see retry_min_gain).
      const double to_beat = have ? result.refinement.fitness : 0.0;
      if (best_alternative && best_alternative->fitness > to_beat + options.retry_min_gain) {
        result.refinement = *best_alternative;
        result.coarse_target_T_source = best_alternative_start;
        result.answer_attempt = best_alternative_attempt;
        have = true;
      }
    }
    if (!have) return first_error;
    result.refined = true;
    result.refine_converged = result.refinement.converged;
    result.target_T_source = result.refinement.target_T_source;
    result.fitness = result.refinement.fitness;
    result.inlier_rmse_m = result.refinement.inlier_rmse_m;
    result.inlier_distance_m = result.refinement.inlier_distance_m;
  } else {
    result.inlier_distance_m = options.refinement.InlierDistance(tf.scale.voxel_equivalent_m());
    ScoreAlignment(sf.cloud, tf.cloud, result.target_T_source, result.inlier_distance_m, &result.fitness,
                   &result.inlier_rmse_m);
  }
  result.fgr.used.clear();  // not needed past this point; keeps the result small
  result.fgr.mutual.clear();
  result.time_ms.refine = MsSince(refine_start);
  result.time_ms.total = MsSince(start);
  return result;
}

StatusOr<std::vector<StatusOr<RegistrationResult>>> RefineRegistration(
    const PointCloud& source, const PointCloud& target, const RegistrationOptions& options,
    const std::vector<Eigen::Matrix4d>& starts, FeatureCache* cache) {
  const auto start = Clock::now();
  RegistrationResult shared;
  StatusOr<PairFeatures> pair = ComputePairFeatures(source, target, options, cache, &shared);
  if (!pair.ok()) return pair.status();
  const RefinementTarget target_search(*pair->target);  // shared by every start
  // The starts are independent: with threads to spare (a registration alone on the server,
  // a screening of a dozen turned starts) they are refined side by side, each on one thread
  // (a refinement's thread count changes no bit, refine.h). Each writes only its own slot.
  const bool side_by_side = starts.size() >= 2 && pair->threads >= 2;
  RefineOptions refinement = options.refinement;
  if (side_by_side) refinement.threads = 1;
  std::vector<StatusOr<RegistrationResult>> out(starts.size(), Internal("not refined"));
  internal::ParallelFor(starts.size(), side_by_side ? pair->threads : 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t k = begin; k < end; ++k) {
      const auto refine_start = Clock::now();
      StatusOr<RefineResult> refined = RefineAlignment(*pair->source, target_search, starts[k], refinement);
      if (!refined.ok()) {
        out[k] = refined.status();
        continue;
      }
      RegistrationResult result = shared;
      result.refinement = *refined;
      result.refined = true;
      result.refine_converged = refined->converged;
      result.coarse_target_T_source = starts[k];
      result.attempts = 1;
      result.answer_attempt = 1;
      result.target_T_source = refined->target_T_source;
      result.fitness = refined->fitness;
      result.inlier_rmse_m = refined->inlier_rmse_m;
      result.inlier_distance_m = refined->inlier_distance_m;
      result.time_ms.refine = MsSince(refine_start);
      result.time_ms.total = MsSince(start);
      out[k] = std::move(result);
    }
  }, /*block=*/1);
  return out;
}

}  // namespace adpro
