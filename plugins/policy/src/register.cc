#include <mimic/plugin.h>

#include "ddpg.h"
#include "explorers.h"

MIMIC_PLUGIN("mimic_policy", "0.1.0") {
  using namespace mimic::policy;
  registrar.Add<Ddpg>("ddpg", "DDPG actor-critic (Lillicrap et al.): replay, target nets, Adam", Ddpg::Schema());
  registrar.Add<HeuristicExplorer>("heuristic", "the paper's H_t: a Broyden image Jacobian steers toward the hand",
                                   HeuristicExplorer::Schema());
  registrar.Add<GaussianExplorer>("gaussian", "Gaussian action noise", GaussianExplorer::Schema());
  registrar.Add<OuExplorer>("ou", "Ornstein-Uhlenbeck action noise", OuExplorer::Schema());
  registrar.Add<ZeroPolicy>("zero", "always 0, learns nothing (the heuristic alone, as a baseline)", mimic::ParamSchema());
  registrar.Add<NoExplorer>("none", "no exploration (evaluation)", mimic::ParamSchema());
}
