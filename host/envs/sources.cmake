# Environments and their reference policies. LunarLander runs on the system's Box2D 2.4
# (Debian's libbox2d-dev), linked PRIVATE into libgladius: no Box2D type is in a public header.
find_package(box2d 2.4 REQUIRED CONFIG)
set(gladius_envs_sources
  envs/env.cpp
  envs/make_env.cpp
  envs/observation_space.cpp
  envs/vector_env.cpp
  envs/cart_pole.cpp
  envs/acrobot.cpp
  envs/lunar_lander.cpp
  envs/lunar_lander_heuristic.cpp
  envs/make_policy.cpp
)
set(gladius_envs_libraries box2d::box2d)
