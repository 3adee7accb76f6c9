// [[measurement_sphere]]: PFC measurement spheres (thesis 6.2.2, E.3) that become time-series columns.
#include <algorithm>
#include <limits>

#include <fmt/format.h>

#include "deck/deck_sections.hpp"

namespace dem::deck_detail {
namespace {

struct Extent {
  Vec3 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  Vec3 hi{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  bool any = false;
};

// The axis-aligned bounding box of the deck's [[box]] tables (read_boxes has reported any that are invalid;
// those are left out here).
Extent bin_extent(Section& root) {
  Extent e;
  const toml::node* n = root.node("box");
  const toml::array* boxes = n ? n->as_array() : nullptr;
  if (!boxes) return e;
  for (const toml::node& b : *boxes) {
    const toml::table* t = b.as_table();
    if (!t) continue;
    const toml::node* lo = t->get("min");
    const toml::node* hi = t->get("max");
    Vec3 l, h;
    std::string why;
    if (!lo || !hi || !to_vec3(*lo, l, why) || !to_vec3(*hi, h, why)) continue;
    for (int i = 0; i < 3; ++i) {
      e.lo[i] = std::min(e.lo[i], l[i]);
      e.hi[i] = std::max(e.hi[i], h[i]);
    }
    e.any = true;
  }
  return e;
}

std::string vec_text(const Vec3& v) { return fmt::format("[{}, {}, {}]", v.x, v.y, v.z); }

}  // namespace

void read_measurement_spheres(Section& root, SimulationSpec& spec) {
  const Extent bin = bin_extent(root);
  for (Section& s : root.children("measurement_sphere")) {
    MeasurementSphereSpec m;
    bool ok = s.string("name", m.name, Need::Required);
    if (ok && m.name.empty()) {
      s.error("name", "must not be empty");
      ok = false;
    }
    if (ok && std::any_of(spec.measurement_spheres.begin(), spec.measurement_spheres.end(),
                          [&](const MeasurementSphereSpec& o) { return o.name == m.name; }))
      s.error("name", fmt::format("another measurement sphere is already named \"{}\"", m.name));
    const bool have_center = s.vec3("center", m.center, Need::Required);
    const bool have_radius = s.number("radius", m.radius, kPositive, Need::Required);
    s.finish();
    if (have_center && have_radius && bin.any) {
      for (int i = 0; i < 3; ++i) {
        if (m.center[i] - m.radius < bin.lo[i] || m.center[i] + m.radius > bin.hi[i]) {
          s.error("center", fmt::format("measurement sphere outside the bin: centre {} with radius {} reaches past the "
                                        "[[box]] extent {} to {} along {}", vec_text(m.center), m.radius,
                                        vec_text(bin.lo), vec_text(bin.hi), "xyz"[i]));
          break;
        }
      }
    }
    spec.measurement_spheres.push_back(std::move(m));
  }
}

}  // namespace dem::deck_detail
