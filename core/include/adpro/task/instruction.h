// Instruction embeddings for the place-twin task. There is no CLIP here, so each phrase gets
// a fixed 512-d unit vector drawn from a generator seeded by the phrase's text (stable across
// runs and platforms), and a paraphrase is modelled as that vector plus a little noise,
// renormalized. The network only ever sees the vectors.
#pragma once
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace adpro::task {

inline constexpr int kInstructionDim = 512;

// Which twin the instruction names when two stand in the scene. The robot stands at the
// world origin facing +x: "left" is +y, "nearest" is the smaller horizontal distance to it.
enum class TwinSelector { kOnly, kLeft, kRight, kNearest, kFarthest };

// The phrase for holding `shape_name` and placing it on the twin `selector` names;
// `template_index` picks one of the phrasings (taken modulo their number).
std::string InstructionText(const std::string& shape_name, TwinSelector selector,
                            int template_index);
int InstructionTemplateCount(TwinSelector selector);

// The phrase's fixed unit vector (kInstructionDim floats).
std::vector<float> PhraseEmbedding(const std::string& phrase);

// PhraseEmbedding(phrase) + noise_std / sqrt(dim) * N(0, I), renormalized to unit length.
std::vector<float> ParaphraseEmbedding(const std::string& phrase, double noise_std,
                                       std::mt19937_64& rng);

}  // namespace adpro::task
