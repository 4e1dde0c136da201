// dsh/scene.hpp — umbrella header of dsh::scene: cameras, block grids, their
// visibility order and projected screen rects (the geometry that turns a volume
// decomposition into a layout). Needs GLM; link dsh::scene. The pure layer
// (dsh/dsh.hpp) never includes it.
#pragma once

#include "dsh/scene/camera.hpp"
#include "dsh/scene/order.hpp"
