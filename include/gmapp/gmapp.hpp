// gmapp/gmapp.hpp — the umbrella header.
#pragma once

#include "gmapp/core/config.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/core/vec3.hpp"
#include "gmapp/exec/force_engine.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/exec/query.hpp"
#include "gmapp/heuristics/list.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "gmapp/math/motor.hpp"
#include "gmapp/math/twist.hpp"
#include "gmapp/robot/panda.hpp"
#include "gmapp/world/grid_index.hpp"
#include "gmapp/world/primitives.hpp"
#include "gmapp/world/snapshot.hpp"
#include "gmapp/world/sphere_world.hpp"
#include "gmapp/world/world_io.hpp"
