#include "core/system.hpp"

#include <algorithm>
#include <cmath>

#include "core/leapfrog.hpp"
#include "core/servo_target.hpp"

namespace dem {

System::System(const SimulationSpec& spec)
    : material_specs_(spec.materials),
      materials_(spec.materials),
      law_(spec.law),
      skin_(spec.skin),
      damping_(spec.damping),
      bond_spec_(spec.bonds),
      gravity_(spec.gravity) {
  for (const WallSpec& w : spec.walls) walls.emplace_back(w);
  wall_loads_.resize(walls.size());
  acc_.wall_work.assign(walls.size(), FixedSum{});
}

void System::set_ball_friction(std::optional<double> mu) {
  std::vector<MaterialSpec> m = material_specs_;
  if (mu)
    for (MaterialSpec& s : m) s.friction = *mu;
  materials_ = MaterialTable(m);
}

void System::set_wall_friction(const std::vector<WallFrictionSpec>& overrides) {
  for (Wall& w : walls) {
    const auto o = std::find_if(overrides.begin(), overrides.end(),
                                [&](const WallFrictionSpec& e) { return e.wall == w.name(); });
    w.set_stage_friction(o == overrides.end() ? std::nullopt : std::optional<double>(o->friction));
  }
}

void System::step() {
  compute_forces();
  update_servos();
  integrate();
  time_ += dt_;
  ++counters_.steps;
}

void System::compute_forces() {
  ensure_neighbors();
  const std::size_t n = particles.size();
  std::fill(particles.force.begin(), particles.force.begin() + static_cast<std::ptrdiff_t>(n), Vec3{});
  std::fill(particles.moment.begin(), particles.moment.begin() + static_cast<std::ptrdiff_t>(n), Vec3{});
  if (damping_.viscous_normal > 0.0 || damping_.viscous_shear > 0.0) {
    dash_force_.assign(n, Vec3{});
    dash_moment_.assign(n, Vec3{});
  } else {
    dash_force_.clear();
    dash_moment_.clear();
  }
  // Per-ball stress for the step whose end is a requested row: one test here, none in the pair loops' hot path.
  const bool stress = stress_once_ || (stress_every_ > 0 && (counters_.steps + 1) % stress_every_ == 0);
  stress_once_ = false;
  if (stress) ball_stress_.assign(n, BallStress{});
  stress_valid_ = stress;
  ball_ball_pass();
  remove_broken_bonds();
  wall_pass();
}

// Servo walls (spec.hpp, ServoSpec): the load and the contact stiffness are global sums, so every rank moves
// the wall by the same bits.
void System::update_servos() {
  std::vector<FixedSum> sums;
  for (std::size_t w = 0; w < walls.size(); ++w)
    if (walls[w].spec().servo.enabled) {
      sums.push_back(wall_loads_[w].force.x);
      sums.push_back(wall_loads_[w].force.y);
      sums.push_back(wall_loads_[w].force.z);
      sums.push_back(wall_loads_[w].stiffness);
    }
  if (sums.empty()) return;
  if (exchange_) exchange_->sum_over_ranks(sums);
  std::size_t k = 0;
  for (Wall& wall : walls) {
    const ServoSpec& sv = wall.spec().servo;
    if (!sv.enabled) continue;
    const Vec3 f{sums[k].value(), sums[k + 1].value(), sums[k + 2].value()};
    const double stiffness = sums[k + 3].value() * kStiffnessUnit;
    k += 4;
    if (time_ < sv.start) continue;
    const double load = -dot(f, sv.direction);  // the balls push the wall back against its advance
    const double target = servo_target(sv, time_);  // constant, or cycled (servo_target.hpp)
    const double u_p = stiffness > 0.0 ? sv.relaxation / (stiffness * dt_) * (target - load)
                                       : (target > load ? sv.max_speed : -sv.max_speed);
    double u = u_p;
    if (sv.integral_time > 0.0) {
      // PI (spec.hpp ServoSpec). Out of contact the wall approaches at max_speed and the integral restarts from
      // zero; it does not grow while the total is saturated the same way (anti-windup by conditional integration).
      double s = 0.0;
      if (stiffness > 0.0) {
        s = wall.servo_integral();
        const double total = u_p + s;
        if (std::abs(total) < sv.max_speed || total * u_p < 0.0) s += u_p * dt_ / sv.integral_time;
        s = std::clamp(s, -sv.max_speed, sv.max_speed);
      }
      wall.set_servo_integral(s);
      u = u_p + s;
    }
    u = std::clamp(u, -sv.max_speed, sv.max_speed);
    wall.set_servo_state(wall.servo_offset() + u * dt_, u);
  }
}

void System::ensure_neighbors() {
  for (Wall& w : walls) w.set_time(time_);
  bool rebuild = !lists_valid_ || x_at_build_.size() != particles.size();
  if (rebuild) {
    ++rebuild_causes_.invalidated;
  } else {
    const RebuildCause c = needs_rebuild();
    rebuild = c != RebuildCause::None;
    rebuild_causes_.ball_motion += c == RebuildCause::BallMotion;
    rebuild_causes_.wall_motion += c == RebuildCause::WallMotion;
  }
  if (exchange_) {
    rebuild = exchange_->any_rank(rebuild);
    if (rebuild) exchange_->migrate_and_build_ghosts(*this);
    else exchange_->refresh_ghosts(*this);
    ghosts_step_ = counters_.steps;
  }
  if (rebuild) rebuild_neighbors();
}

void System::refresh_ghosts_now() {
  // The same test on every rank: the steps are global, and so are the calls that invalidate the lists (a restart,
  // a removal, a wall switched), after which the ghost copies wait for the next rebuild to be made again.
  if (!exchange_ || !lists_valid_ || ghosts_step_ < 0 || ghosts_step_ == counters_.steps) return;
  exchange_->refresh_ghosts(*this);
  ghosts_step_ = counters_.steps;
}

// Law of motion (A.4.9-A.4.11) with local non-viscous damping (A.6.1-A.6.5) on each of the six degrees of freedom,
// and the work of gravity and damping over the step (leapfrog.cpp).
void System::integrate() {
  LeapfrogBalls b;
  b.n = particles.n_owned;
  b.mass = particles.mass.data();
  b.inertia = particles.inertia.data();
  b.flags = particles.flags.data();
  b.force = particles.force.data();
  b.moment = particles.moment.data();
  if (!dash_force_.empty()) {
    b.dash_force = dash_force_.data();
    b.dash_moment = dash_moment_.data();
  }
  b.x = particles.x.data();
  b.v = particles.v.data();
  b.w = particles.w.data();
  b.v_prev = particles.v_prev.data();
  b.w_prev = particles.w_prev.data();
  const LeapfrogWork work = leapfrog_step(b, gravity_, damping_.local, dt_);
  acc_.gravity_work += work.gravity;  // += carries: the lazy sums are normalised here
  acc_.local_damping += work.local_damping;
  acc_.viscous += work.viscous;
}

std::size_t System::intact_contact_bonds() const {
  std::size_t c = 0;
  for (const ContactState& s : pairs_.state) c += (s.flags & kContactBonded) ? 1 : 0;
  return c;
}

std::size_t System::active_contacts() const {
  std::size_t c = 0;
  for (const ContactState& s : pairs_.state) c += s.active() ? 1 : 0;
  for (const ContactState& s : wall_pairs_.state) c += s.active() ? 1 : 0;
  return c;
}

std::size_t System::install_bonds() {
  // Pairs are looked for among the neighbour candidates, which reach only as far as the skin: with a wider
  // install gap, pairs between skin and gap were silently left unbonded. Such a gap gets a list built with it
  // (a wider list stays valid under the smaller skin, so it is kept).
  if (bond_spec_.install_gap > skin_) {
    const double skin = skin_;
    skin_ = bond_spec_.install_gap;
    lists_valid_ = false;
    ensure_neighbors();
    skin_ = skin;
  } else {
    ensure_neighbors();
  }
  std::size_t made = 0;
  const double gap_max = bond_spec_.install_gap;
  Bonds fresh;
  std::size_t kb = 0;  // merge with existing bonds (both sorted by key)
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    const std::uint32_t ia = pairs_.a[k], ib = pairs_.b[k];
    const double gap = norm(particles.x[ib] - particles.x[ia]) - particles.radius[ia] - particles.radius[ib];
    if (gap > gap_max) continue;
    if (ia >= particles.n_owned && ib >= particles.n_owned) continue;
    if (bond_spec_.contact) pairs_.state[k].flags |= kContactBonded;
    if (bond_spec_.parallel) {
      while (kb < bonds_.size() && bonds_.key[kb] < pairs_.key[k]) {
        fresh.a.push_back(bonds_.a[kb]); fresh.b.push_back(bonds_.b[kb]);
        fresh.key.push_back(bonds_.key[kb]); fresh.state.push_back(bonds_.state[kb]); ++kb;
      }
      if (kb < bonds_.size() && bonds_.key[kb] == pairs_.key[k]) continue;  // already bonded
      fresh.a.push_back(ia); fresh.b.push_back(ib); fresh.key.push_back(pairs_.key[k]);
      fresh.state.push_back(ParallelBondState{});
    }
    if (ia < particles.n_owned) ++made;  // a bond across ranks is counted once, by the rank that owns entity A
  }
  for (; kb < bonds_.size(); ++kb) {
    fresh.a.push_back(bonds_.a[kb]); fresh.b.push_back(bonds_.b[kb]);
    fresh.key.push_back(bonds_.key[kb]); fresh.state.push_back(bonds_.state[kb]);
  }
  if (bond_spec_.parallel) bonds_ = std::move(fresh);
  link_bonds();
  return made;
}

}  // namespace dem

namespace dem {
namespace {
// Merges (add_keys, add_states) into the list (keys, states), which is sorted by key with one entry per key (the
// invariant of BallPairs, WallPairs and Bonds): the added entries are sorted, then one linear merge. Where a key is
// in both, the list's entry stays (both copies hold the same bits), and of repeated added keys the first.
template <class Key, class State, class Less>
void merge_sorted(std::vector<Key>& keys, std::vector<State>& states, std::vector<Key> add_keys,
                  std::vector<State> add_states, Less less) {
  std::vector<std::size_t> order(add_keys.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return less(add_keys[a], add_keys[b]); });
  std::vector<Key> nk;
  std::vector<State> ns;
  nk.reserve(keys.size() + add_keys.size());
  ns.reserve(keys.size() + add_keys.size());
  auto keep = [&](const Key& key, const State& state) {
    if (!nk.empty() && !less(nk.back(), key)) return;  // a repeated key
    nk.push_back(key);
    ns.push_back(state);
  };
  std::size_t i = 0, j = 0;
  while (i < keys.size() || j < order.size()) {
    const bool from_list = j == order.size() || (i < keys.size() && !less(add_keys[order[j]], keys[i]));
    if (from_list) { keep(keys[i], states[i]); ++i; }
    else { keep(add_keys[order[j]], add_states[order[j]]); ++j; }
  }
  keys = std::move(nk);
  states = std::move(ns);
}
}  // namespace

void System::add_history(std::vector<PairKey> keys, std::vector<ContactState> states) {
  merge_sorted(pairs_.key, pairs_.state, std::move(keys), std::move(states), std::less<PairKey>{});
  pairs_.a.assign(pairs_.key.size(), 0);  // local indices are set by the next rebuild
  pairs_.b.assign(pairs_.key.size(), 0);
  lists_valid_ = false;
}

void System::add_wall_history(std::vector<std::uint32_t> wall, std::vector<GlobalId> gid, std::vector<ContactState> states) {
  struct WK { std::uint32_t w; GlobalId g; };
  std::vector<WK> old(wall_pairs_.size()), add(wall.size());
  for (std::size_t k = 0; k < old.size(); ++k) old[k] = {wall_pairs_.wall[k], wall_pairs_.gid[k]};
  for (std::size_t k = 0; k < add.size(); ++k) add[k] = {wall[k], gid[k]};
  merge_sorted(old, wall_pairs_.state, std::move(add), std::move(states),
               [](const WK& a, const WK& b) { return a.w < b.w || (a.w == b.w && a.g < b.g); });
  wall_pairs_.wall.resize(old.size());
  wall_pairs_.gid.resize(old.size());
  for (std::size_t k = 0; k < old.size(); ++k) { wall_pairs_.wall[k] = old[k].w; wall_pairs_.gid[k] = old[k].g; }
  wall_pairs_.ball.assign(old.size(), 0);
  lists_valid_ = false;
}

void System::add_bonds(std::vector<PairKey> keys, std::vector<ParallelBondState> states) {
  merge_sorted(bonds_.key, bonds_.state, std::move(keys), std::move(states), std::less<PairKey>{});
  bonds_.a.assign(bonds_.key.size(), 0);
  bonds_.b.assign(bonds_.key.size(), 0);
  lists_valid_ = false;
}

}  // namespace dem
