// Umbrella header of the gladius library.
#pragma once

#include "gladius/adam.hpp"
#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/dataset.hpp"
#include "gladius/mlp.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/philox.hpp"
#include "gladius/soft_bellman.hpp"
#include "gladius/version.hpp"
