// Scene checks beyond each key's own range (scene.cpp's loader calls them
// once the keys are read): what would make a start mean nothing or its
// numbers overflow. Each throws SceneError naming the key.
#pragma once

#include "loader_dem/scene.h"

namespace loader_dem {

// Wall points within 10 domain sizes of the domain, a bucket outline that
// fits in the domain's size, listed discs no faster than a checkpoint's
// bound (checkpoint.h): a bucket point at 1e300 m made the area, the forces
// and forces.csv inf and NaN, a listed disc at 1e300 m/s energy.csv's.
void check_physical_sizes(const Scene& s);

// No two particles.list discs on one centre: such a pair has no contact
// direction, cannot be pushed apart, and the guard stopped the run at t = 0
// on an energy jump. Names the later row. A sort of the list.
void check_distinct_centres(const Scene& s);

}  // namespace loader_dem
