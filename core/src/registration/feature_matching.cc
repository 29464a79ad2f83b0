#include "adpro/registration/feature_matching.h"

#include <limits>
#include <random>
#include <thread>

#include "adpro/random.h"
#include "parallel_for.h"

namespace adpro {
namespace {

// Columns of `features` at the valid points, and their original indices.
void CompactValid(const CloudFeatures& f, Eigen::MatrixXf* columns, std::vector<std::uint32_t>* index) {
  index->clear();
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (f.valid[i]) index->push_back(static_cast<std::uint32_t>(i));
  }
  columns->resize(kFpfhDimension, static_cast<Eigen::Index>(index->size()));
  for (std::size_t k = 0; k < index->size(); ++k) {
    columns->col(static_cast<Eigen::Index>(k)) = f.fpfh.col((*index)[k]);
  }
}

}  // namespace

std::vector<Correspondence> MutualFeatureMatches(const CloudFeatures& source,
                                                 const CloudFeatures& target, int threads) {
  Eigen::MatrixXf fs, ft;
  std::vector<std::uint32_t> source_index, target_index;
  CompactValid(source, &fs, &source_index);
  CompactValid(target, &ft, &target_index);
  const Eigen::Index ns = fs.cols();
  const Eigen::Index nt = ft.cols();
  if (ns == 0 || nt == 0) return {};

  // ||a - b||^2 = ||a||^2 + ||b||^2 - 2 a.b; ||a||^2 is constant along each argmin it joins.
  const Eigen::VectorXf source_sq = fs.colwise().squaredNorm().transpose();
  const Eigen::VectorXf target_sq = ft.colwise().squaredNorm().transpose();
  std::vector<Eigen::Index> best_target_of_source(static_cast<std::size_t>(ns), -1);

  // Blocks of source columns; each thread keeps its own running minimum per target.
  constexpr Eigen::Index kBlock = 256;
  const int t = std::max(1, internal::ResolveThreadCount(threads));
  std::vector<Eigen::VectorXf> thread_best_value(static_cast<std::size_t>(t),
                                                 Eigen::VectorXf::Constant(nt, std::numeric_limits<float>::infinity()));
  std::vector<Eigen::VectorXi> thread_best_source(static_cast<std::size_t>(t), Eigen::VectorXi::Constant(nt, -1));
  const Eigen::Index blocks = (ns + kBlock - 1) / kBlock;
  std::vector<std::thread> workers;
  auto work = [&](int worker) {
    Eigen::MatrixXf dots;
    Eigen::VectorXf& best_value = thread_best_value[static_cast<std::size_t>(worker)];
    Eigen::VectorXi& best_source = thread_best_source[static_cast<std::size_t>(worker)];
    for (Eigen::Index b = worker; b < blocks; b += t) {
      const Eigen::Index begin = b * kBlock;
      const Eigen::Index width = std::min(kBlock, ns - begin);
      dots.noalias() = ft.transpose() * fs.middleCols(begin, width);  // nt x width
      for (Eigen::Index c = 0; c < width; ++c) {
        const Eigen::Index s = begin + c;
        // Nearest target of source s: min over rows of ||t||^2 - 2 t.s.
        Eigen::Index row;
        (target_sq - 2.f * dots.col(c)).minCoeff(&row);
        best_target_of_source[static_cast<std::size_t>(s)] = row;
        // Running nearest source of every target: ||s||^2 - 2 t.s.
        const float s_sq = source_sq[s];
        const float* d = dots.col(c).data();
        float* bv = best_value.data();
        int* bs = best_source.data();
        for (Eigen::Index r = 0; r < nt; ++r) {
          const float v = s_sq - 2.f * d[r];
          if (v < bv[r]) {
            bv[r] = v;
            bs[r] = static_cast<int>(s);
          }
        }
      }
    }
  };
  for (int w = 1; w < t; ++w) workers.emplace_back(work, w);
  work(0);
  for (auto& w : workers) w.join();

  // Merge the per-thread minima (ties go to the lower source index, as a serial scan would).
  Eigen::VectorXi best_source_of_target = thread_best_source[0];
  Eigen::VectorXf best_value = thread_best_value[0];
  for (int w = 1; w < t; ++w) {
    for (Eigen::Index r = 0; r < nt; ++r) {
      const float v = thread_best_value[static_cast<std::size_t>(w)][r];
      const int s = thread_best_source[static_cast<std::size_t>(w)][r];
      if (v < best_value[r] || (v == best_value[r] && s < best_source_of_target[r])) {
        best_value[r] = v;
        best_source_of_target[r] = s;
      }
    }
  }

  std::vector<Correspondence> matches;
  for (Eigen::Index s = 0; s < ns; ++s) {
    const Eigen::Index r = best_target_of_source[static_cast<std::size_t>(s)];
    if (r >= 0 && best_source_of_target[r] == s) {
      matches.push_back({source_index[static_cast<std::size_t>(s)], target_index[static_cast<std::size_t>(r)]});
    }
  }
  return matches;
}

std::vector<Correspondence> TupleTest(const std::vector<Correspondence>& matches,
                                      const PointCloud& source, const PointCloud& target,
                                      const TupleTestOptions& options) {
  std::vector<Correspondence> kept;
  const std::size_t n = matches.size();
  if (n == 0) return kept;
  std::mt19937_64 rng(options.seed);
  const double tau = options.tuple_scale;
  const std::size_t trials = static_cast<std::size_t>(options.trials_per_match) * n;
  int accepted = 0;
  for (std::size_t trial = 0; trial < trials && accepted < options.maximum_tuple_count; ++trial) {
    const Correspondence c[3] = {matches[UniformIndex(rng, n)], matches[UniformIndex(rng, n)],
                                 matches[UniformIndex(rng, n)]};
    bool ok = true;
    for (int e = 0; e < 3 && ok; ++e) {
      const Correspondence& a = c[e];
      const Correspondence& b = c[(e + 1) % 3];
      const double ls = (source.points[a.source] - source.points[b.source]).norm();
      const double lt = (target.points[a.target] - target.points[b.target]).norm();
      ok = tau * ls < lt && lt < ls / tau;
    }
    if (!ok) continue;
    kept.insert(kept.end(), {c[0], c[1], c[2]});
    ++accepted;
  }
  return kept;
}

}  // namespace adpro
