#pragma once
// A public header that leaks Bullet, HDF5 and nlohmann/json: scripts/public-headers.py must refuse it
// (ctest style.public_headers_refuses_a_leak).
#include <btBulletDynamicsCommon.h>
#include <hdf5.h>

#include <nlohmann/json.hpp>

namespace eti::leaky {
hid_t open_leaky();
}  // namespace eti::leaky
