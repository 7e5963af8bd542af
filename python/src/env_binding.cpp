// gladius._gladius.Env: the C++ environments (gladius/envs.hpp) for the Gymnasium wrapper in
// python/gladius/envs.py (docs/DESIGN.md section 14). The wrapper owns the Gymnasium API (spaces,
// seeding, info dicts); this layer only steps the C++ environment and hands observations over
// as float32 numpy arrays.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "gladius/envs.hpp"
#include "gladius/observation_space.hpp"
#include "numpy_arrays.hpp"

namespace nb = nanobind;

namespace gladius::python {
namespace {

nb::object observation_array(std::vector<float> obs) {
  const std::size_t n = obs.size();
  return numpy_array(std::move(obs), {n});
}

class PyEnv {
 public:
  explicit PyEnv(const std::string& id) : env_(make_env(id)) {}

  // seed set: the episode's randomness is a pure function of it; unset: the stream continues.
  nb::object reset(std::optional<std::uint64_t> seed) {
    return observation_array(seed ? env_->reset(*seed) : env_->reset());
  }
  nb::tuple step(int action) {
    StepResult r = env_->step(action);
    return nb::make_tuple(observation_array(std::move(r.observation)), r.reward, r.terminated,
                          r.truncated);
  }
  std::vector<double> state() const { return env_->state(); }
  void set_state(const std::vector<double>& state) { env_->set_state(state); }

  std::string id() const { return env_->id(); }
  int observation_dim() const { return env_->observation_dim(); }
  int num_actions() const { return env_->num_actions(); }
  int max_episode_steps() const { return env_->max_episode_steps(); }
  std::int64_t elapsed_steps() const { return env_->elapsed_steps(); }
  bool episode_over() const { return env_->episode_over(); }

 private:
  std::unique_ptr<Env> env_;
};

nb::tuple observation_bounds(const std::string& id) {
  ObservationBox box = observation_box(id);
  return nb::make_tuple(observation_array(std::move(box.low)),
                        observation_array(std::move(box.high)));
}

}  // namespace

void bind_env(nb::module_& m) {
  nb::class_<PyEnv>(m, "Env", "One C++ environment (gladius/envs.hpp).")
      .def(nb::init<const std::string&>(), nb::arg("id"))
      .def("reset", &PyEnv::reset, nb::arg("seed").none())
      .def("step", &PyEnv::step, nb::arg("action"), "(observation, reward, terminated, truncated)")
      .def_prop_rw("state", &PyEnv::state, &PyEnv::set_state,
                   "The physical state in Gymnasium's layout (env.unwrapped.state).")
      .def_prop_ro("id", &PyEnv::id)
      .def_prop_ro("observation_dim", &PyEnv::observation_dim)
      .def_prop_ro("num_actions", &PyEnv::num_actions)
      .def_prop_ro("max_episode_steps", &PyEnv::max_episode_steps)
      .def_prop_ro("elapsed_steps", &PyEnv::elapsed_steps)
      .def_prop_ro("episode_over", &PyEnv::episode_over);
  m.def("known_env_ids", &known_env_ids);
  m.def("observation_bounds", &observation_bounds, nb::arg("id"),
        "(low, high) of the environment's Box observation space, float32.");
}

}  // namespace gladius::python
