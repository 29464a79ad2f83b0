#include "adpro/task/instruction.h"

#include <cmath>

#include "adpro/random.h"

namespace adpro::task {
namespace {

// FNV-1a: a fixed, portable hash, so the phrase -> vector map never changes.
std::uint64_t PhraseSeed(const std::string& phrase) {
  std::uint64_t hash = 14695981039346656037ull;
  for (const unsigned char c : phrase) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

void Normalize(std::vector<double>* v) {
  double norm = 0;
  for (const double x : *v) norm += x * x;
  norm = std::sqrt(norm);
  for (double& x : *v) x /= norm;
}

const std::vector<std::string>& Templates(TwinSelector selector) {
  // "{}" is replaced by the shape's name.
  static const std::vector<std::string> only = {"put the {} on the other {}",
                                                "place the {} onto its twin",
                                                "stack the {} on the matching {}"};
  static const std::vector<std::string> left = {"put the {} on the left {}",
                                                "place the {} onto the {} on the left"};
  static const std::vector<std::string> right = {"put the {} on the right {}",
                                                 "place the {} onto the {} on the right"};
  static const std::vector<std::string> nearest = {
      "put the {} on the {} nearest the robot", "place the {} onto the closer {}"};
  static const std::vector<std::string> farthest = {
      "put the {} on the {} farthest from the robot", "place the {} onto the farther {}"};
  switch (selector) {
    case TwinSelector::kLeft: return left;
    case TwinSelector::kRight: return right;
    case TwinSelector::kNearest: return nearest;
    case TwinSelector::kFarthest: return farthest;
    case TwinSelector::kOnly: break;
  }
  return only;
}

}  // namespace

int InstructionTemplateCount(TwinSelector selector) {
  return static_cast<int>(Templates(selector).size());
}

std::string InstructionText(const std::string& shape_name, TwinSelector selector,
                            int template_index) {
  const auto& templates = Templates(selector);
  const int count = static_cast<int>(templates.size());
  std::string text = templates[static_cast<std::size_t>(((template_index % count) + count) % count)];
  for (std::size_t at = text.find("{}"); at != std::string::npos; at = text.find("{}", at)) {
    text.replace(at, 2, shape_name);
    at += shape_name.size();
  }
  return text;
}

std::vector<float> PhraseEmbedding(const std::string& phrase) {
  std::mt19937_64 rng(PhraseSeed(phrase));
  std::vector<double> v(kInstructionDim);
  for (double& x : v) x = StandardNormal(rng);
  Normalize(&v);
  return std::vector<float>(v.begin(), v.end());
}

std::vector<float> ParaphraseEmbedding(const std::string& phrase, double noise_std,
                                       std::mt19937_64& rng) {
  const std::vector<float> base = PhraseEmbedding(phrase);
  std::vector<double> v(base.begin(), base.end());
  const double scale = noise_std / std::sqrt(static_cast<double>(kInstructionDim));
  for (double& x : v) x += scale * StandardNormal(rng);
  Normalize(&v);
  return std::vector<float>(v.begin(), v.end());
}

}  // namespace adpro::task
