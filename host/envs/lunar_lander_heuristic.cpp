#include "host/envs/lunar_lander_heuristic.hpp"

#include <algorithm>
#include <cmath>

#include "host/envs/lunar_lander.hpp"

namespace gladius::envs {

// In float32 throughout, as Gymnasium evaluates it on the float32 observation (numpy 2 keeps
// float32 scalars float32 against Python floats), so the thresholds cut at the same places.
int LunarLanderHeuristic::act(std::span<const float> s) {
  // Angle should point towards the centre.
  const float angle_targ = std::clamp(s[0] * 0.5f + s[2] * 1.0f, -kMaxAngle, kMaxAngle);
  const float hover_targ = kHoverPerOffset * std::abs(s[0]);
  float angle_todo = (angle_targ - s[4]) * 0.5f - s[5] * 1.0f;
  float hover_todo = (hover_targ - s[1]) * 0.5f - s[3] * 0.5f;
  if (s[6] != 0.0f || s[7] != 0.0f) {  // legs have contact: only slow the fall
    angle_todo = 0;
    hover_todo = -s[3] * 0.5f;
  }
  if (hover_todo > std::abs(angle_todo) && hover_todo > kDeadband) return LunarLander::kFireMain;
  if (angle_todo < -kDeadband) return LunarLander::kFireRight;
  if (angle_todo > +kDeadband) return LunarLander::kFireLeft;
  return LunarLander::kNoop;
}

}  // namespace gladius::envs
