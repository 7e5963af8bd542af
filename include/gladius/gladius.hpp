// Umbrella header of the gladius library.
#pragma once

#include "gladius/adam.hpp"
#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/collection.hpp"
#include "gladius/dataset.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/mlp.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/philox.hpp"
#include "gladius/policies.hpp"
#include "gladius/ppo.hpp"
#include "gladius/soft_bellman.hpp"
#include "gladius/tabular_mdp.hpp"
#include "gladius/version.hpp"
