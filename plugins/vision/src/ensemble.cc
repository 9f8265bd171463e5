#include "ensemble.h"

namespace mimic::vision {

ParamSchema Ensemble::Schema() {
  ParamSchema s;
  s.ComponentList("members", Interface::kEstimator,
                  "the estimators averaged, all of one grid (e.g. imitation_cnn components trained by their own "
                  "train_estimator stages); at least two");
  return s;
}

Ensemble::Ensemble(const ComponentContext& ctx) {
  const std::string where = "component '" + ctx.name() + "' (ensemble)";
  names_ = ctx.params().GetStrings("members");
  if (names_.size() < 2) {
    throw Error(where + ": parameter 'members' needs at least two estimators, got " + std::to_string(names_.size()));
  }
  members_ = ctx.ResolveList<PositionEstimator>("members");
  grid_ = members_[0]->grid();
  for (size_t i = 1; i < members_.size(); ++i) {
    if (members_[i]->grid() != grid_) {
      throw Error(where + ": parameter 'members': '" + names_[i] + "' has a " + std::to_string(members_[i]->grid()) +
                  "x" + std::to_string(members_[i]->grid()) + " grid, '" + names_[0] + "' a " + std::to_string(grid_) +
                  "x" + std::to_string(grid_) + " one");
    }
  }
}

Status Ensemble::Locate(const Frame& frame, Estimate& out) {
  const size_t cells = size_t(grid_) * grid_;
  out.grid = grid_;
  out.probs.assign(cells, 0.0f);
  double u = 0.0, v = 0.0;
  int found = 0;
  for (size_t m = 0; m < members_.size(); ++m) {
    const Status s = members_[m]->Locate(frame, one_);
    if (!s.ok()) return Status::Failure("ensemble member '" + names_[m] + "': " + s.message());
    if (!one_.found()) continue;
    if (one_.probs.size() != cells) {
      return Status::Failure("ensemble member '" + names_[m] + "' gave " + std::to_string(one_.probs.size()) +
                             " probabilities for a " + std::to_string(grid_) + "x" + std::to_string(grid_) + " grid");
    }
    for (size_t c = 0; c < cells; ++c) out.probs[c] += one_.probs[c];
    u += one_.point.u;
    v += one_.point.v;
    ++found;
  }
  if (found == 0) {
    out.cell = -1;
    out.confidence = 0.0;
    return Status::Ok();
  }
  for (float& p : out.probs) p /= float(found);
  CompleteEstimate(out);
  out.point = {u / found, v / found};
  return Status::Ok();
}

}  // namespace mimic::vision
