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
  c.q_spec = gladius::MlpSpec{4, hidden, 2};
  c.xi_spec = c.q_spec;
  c.config.hidden = hidden;
  c.config.batch = 8;
  c.config.iterations = 3;
  c.iteration = 3;
  c.config.replicas.clear();
  const gladius::MlpLayout q(c.q_spec), xi(c.xi_spec);
  for (int r = 0; r < replicas; ++r) {
    c.config.replicas.push_back(
        gladius::ReplicaConfig{static_cast<std::uint64_t>(r), 3e-4f, 3e-3f, 1.0f});
    gladius::ReplicaState s;
    s.q_params.assign(q.stride(), 0.25f);
    s.q_adam_m.assign(q.stride(), -0.5f);
    s.q_adam_v.assign(q.stride(), 0.125f);  // a second moment: never negative
    s.xi_params.assign(xi.stride(), -0.75f);
    s.xi_adam_m.assign(xi.stride(), 0.5f);
    s.xi_adam_v.assign(xi.stride(), 0.0625f);
    c.replicas.push_back(std::move(s));
  }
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
    cql.algo = "cql";
    cql.algo_settings = R"({"alpha": 5.0, "target_update_every": 8000})";
    gladius::save_checkpoint(out / "cql.gckpt", cql);
  } catch (const std::exception& e) {
    std::cerr << "gladius_fuzz_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
