// Writes the generated seeds of fuzz_checkpoint into the folder given as the only argument:
// small checkpoints as `gladius train` writes them (one and two replicas, a linear and a
// one-hidden-layer network, Off-GLADIUS and CQL headers), so the fuzzer starts from valid
// files of the current format rather than from bytes it must first discover.
#include <cstdint>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "gladius/checkpoint.hpp"
#include "gladius/mlp.hpp"

namespace {

gladius::Checkpoint tiny(const std::vector<int>& hidden, int replicas) {
  gladius::Checkpoint c;
  gladius::OffGladiusConfig config;
  config.hidden = hidden;
  config.batch = 8;
  config.iterations = 3;
  config.replicas.clear();
  for (int r = 0; r < replicas; ++r) {
    config.replicas.push_back(
        gladius::ReplicaConfig{static_cast<std::uint64_t>(r), 3e-4f, 3e-3f, 1.0f});
  }
  c.config = config;
  c.state.iteration = 3;
  c.state.replicas = replicas;
  auto network = [&](const char* name, float params, float m, float v, std::int64_t step) {
    gladius::NetworkState n;
    n.name = name;
    n.spec = gladius::MlpSpec{4, hidden, 2};
    n.adam_step = step;
    const std::size_t total = n.stride() * static_cast<std::size_t>(replicas);
    n.params.assign(total, params);
    n.adam_m.assign(total, m);
    n.adam_v.assign(total, v);  // a second moment: never negative
    return n;
  };
  c.state.networks = {network("q", 0.25f, -0.5f, 0.125f, 3),
                      network("xi", -0.75f, 0.5f, 0.0625f, 3 * config.xi_steps)};
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: gladius_fuzz_seeds FOLDER\n";
    return 2;
  }
  try {
    const std::filesystem::path out = argv[1];
    std::filesystem::create_directories(out);
    gladius::save_checkpoint(out / "linear-1-replica.gckpt", tiny({}, 1));
    gladius::save_checkpoint(out / "hidden8-2-replicas.gckpt", tiny({8}, 2));
    gladius::Checkpoint cql = tiny({}, 1);
    gladius::CqlConfig cql_config;
    cql_config.common = gladius::common_config(cql.config);
    cql_config.alpha = 5.0f;
    cql_config.target_update_every = 8000;
    cql.config = cql_config;
    gladius::NetworkState& target = cql.state.networks[1];
    target.name = "target";
    target.optimized = false;
    target.adam_m.clear();
    target.adam_v.clear();
    gladius::save_checkpoint(out / "cql.gckpt", cql);
  } catch (const std::exception& e) {
    std::cerr << "gladius_fuzz_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
