// Trains a few Off-GLADIUS iterations on a tabular dataset through the installed library.
#include <gladius/gladius.hpp>
#include <gladius/tabular_mdp.hpp>
#include <iostream>

int main() {
  const gladius::TabularMdp mdp = gladius::TabularMdp::random(4, 2, 3);
  const auto episodes = gladius::sample_tabular_episodes(mdp, 50, 10, 4);
  const gladius::Dataset data = gladius::flatten_episodes(episodes, 4, 2);
  gladius::OffGladiusConfig config;
  config.hidden = {16};
  config.batch = 32;
  config.xi_steps = 2;
  auto backend = gladius::make_cpu_backend(1);
  gladius::OffGladiusTrainer trainer(*backend, data, config);
  trainer.train(20);
  const gladius::TrainingMetrics m = trainer.read_metrics();
  std::cout << "gladius " << GLADIUS_VERSION_STRING << ": " << m.iteration
            << " iterations, descent loss " << m.descent_loss[0] << "\n";
  return m.iteration == 20 ? 0 : 1;
}
