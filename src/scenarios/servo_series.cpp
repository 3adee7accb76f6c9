#include "scenarios/servo_series.hpp"

#include "core/servo_target.hpp"
#include "core/system.hpp"

namespace dem {

std::vector<DerivedQuantity> servo_wall_series(const System& sys) {
  std::vector<DerivedQuantity> out;
  for (std::size_t w = 0; w < sys.walls.size(); ++w) {
    if (!sys.walls[w].spec().servo.enabled) continue;
    DerivedQuantity q;
    const std::string& name = sys.walls[w].name();
    q.names = {"wall." + name + ".servo_offset", "wall." + name + ".servo_target"};
    q.units = {"m", "N"};
    q.sums = 0;
    q.shares = [](const System&) { return std::vector<FixedSum>{}; };
    const System* s = &sys;
    q.derive = [s, w](const std::vector<double>&) {
      const Wall& wall = s->walls[w];
      return std::vector<double>{wall.servo_offset(), servo_target(wall.spec().servo, s->time())};
    };
    out.push_back(std::move(q));
  }
  return out;
}

}  // namespace dem
