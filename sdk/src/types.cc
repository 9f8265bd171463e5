#include "mimic/types.h"

#include <algorithm>
#include <cmath>

#include "mimic/error.h"

namespace mimic {

int CellOf(double u, double v, int grid) {
  const int col = std::clamp(static_cast<int>(std::floor(u * grid)), 0, grid - 1);
  const int row = std::clamp(static_cast<int>(std::floor(v * grid)), 0, grid - 1);
  return row * grid + col;
}

ImagePoint CellCenter(int cell, int grid) {
  return {(cell % grid + 0.5) / grid, (cell / grid + 0.5) / grid};
}

const char* ToString(LabelKind kind) { return kind == LabelKind::kHand ? "hand" : "robot"; }

const char* ToString(JointType type) {
  switch (type) {
    case JointType::kRevolute: return "revolute";
    case JointType::kContinuous: return "continuous";
    case JointType::kPrismatic: return "prismatic";
  }
  return "?";
}

const Label* Frame::Find(LabelKind kind) const {
  for (const Label& l : labels) {
    if (l.kind == kind) return &l;
  }
  return nullptr;
}

void CompleteEstimate(Estimate& e) {
  const size_t n = static_cast<size_t>(e.grid) * e.grid;
  if (e.grid <= 0 || e.probs.size() != n) {
    throw Error("CompleteEstimate: grid " + std::to_string(e.grid) + " needs " +
                std::to_string(n) + " probabilities, got " + std::to_string(e.probs.size()));
  }
  double sum = 0.0;
  for (float p : e.probs) sum += p;
  if (!(sum > 0.0) || !std::isfinite(sum)) {
    e.cell = -1;
    e.confidence = 0.0;
    return;
  }
  double u = 0.0, v = 0.0;
  int best = 0;
  for (size_t i = 0; i < n; ++i) {
    e.probs[i] = static_cast<float>(e.probs[i] / sum);
    const ImagePoint c = CellCenter(static_cast<int>(i), e.grid);
    u += e.probs[i] * c.u;
    v += e.probs[i] * c.v;
    if (e.probs[i] > e.probs[best]) best = static_cast<int>(i);
  }
  e.cell = best;
  e.point = {u, v};
  e.confidence = e.probs[best];
}

}  // namespace mimic
