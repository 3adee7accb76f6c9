#include "core/system.hpp"

#include <algorithm>
#include <cmath>

namespace dem {

System::System(const SimulationSpec& spec)
    : materials_(spec.materials),
      law_(spec.law),
      skin_(spec.skin),
      damping_(spec.damping),
      bond_spec_(spec.bonds),
      gravity_(spec.gravity) {
  for (const WallSpec& w : spec.walls) walls.emplace_back(w);
  wall_loads_.resize(walls.size());
  acc_.wall_work.assign(walls.size(), FixedSum{});
}

void System::step() {
  compute_forces();
  integrate();
  time_ += dt_;
  ++counters_.steps;
}

void System::compute_forces() {
  for (Wall& w : walls) w.set_time(time_);
  if (!lists_valid_ || needs_rebuild()) rebuild_neighbors();
  const std::size_t n = particles.size();
  std::fill(particles.force.begin(), particles.force.begin() + static_cast<std::ptrdiff_t>(n), Vec3{});
  std::fill(particles.moment.begin(), particles.moment.begin() + static_cast<std::ptrdiff_t>(n), Vec3{});
  estimate_velocities_at_t();
  ball_ball_pass();
  bond_pass();
  wall_pass();
}

void System::ensure_neighbors() {
  for (Wall& w : walls) w.set_time(time_);
  if (!lists_valid_ || needs_rebuild()) rebuild_neighbors();
}

void System::estimate_velocities_at_t() {
  const bool needed = damping_.local > 0.0;  // only local damping uses the estimate at t
  if (!needed) return;
  const std::size_t n = particles.size();
  v_t_.resize(n);
  w_t_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    v_t_[i] = 1.5 * particles.v[i] - 0.5 * particles.v_prev[i];  // (3.3.5), one half step back
    w_t_[i] = 1.5 * particles.w[i] - 0.5 * particles.w_prev[i];
  }
}

// Law of motion (A.4.9-A.4.11) with local non-viscous damping (A.6.1-A.6.5) on each of the six degrees of freedom.
void System::integrate() {
  const std::size_t n = particles.n_owned;
  const double alpha = damping_.local;
  const double dt = dt_;
  FixedSum grav, local;
  for (std::size_t i = 0; i < n; ++i) {
    const double m = particles.mass[i];
    const std::uint8_t fl = particles.flags[i];
    const Vec3 v_old = particles.v[i];
    const Vec3 w_old = particles.w[i];
    if (!(fl & kFixTranslation)) {
      Vec3 f = particles.force[i] + m * gravity_;  // generalised force includes gravity (A.6.1)
      Vec3 fd{};
      if (alpha > 0.0) {
        const Vec3& vt = v_t_[i];
        for (int c = 0; c < 3; ++c) fd[c] = vt[c] > 0.0 ? -alpha * std::abs(f[c]) : (vt[c] < 0.0 ? alpha * std::abs(f[c]) : 0.0);  // (A.6.3)
        f += fd;
      }
      const Vec3 v_new = v_old + (dt / m) * f;  // (A.4.9)
      const Vec3 v_mid = 0.5 * (v_old + v_new);
      grav.add(m * dot(gravity_, v_mid) * dt);
      if (alpha > 0.0) local.add(-dot(fd, v_mid) * dt);
      particles.v_prev[i] = v_old;
      particles.v[i] = v_new;
      particles.x[i] += dt * v_new;  // (A.4.11)
    } else {
      particles.v_prev[i] = v_old;
      particles.x[i] += dt * v_old;
    }
    if (!(fl & kFixSpin)) {
      Vec3 mo = particles.moment[i];
      Vec3 md{};
      if (alpha > 0.0) {
        const Vec3& wt = w_t_[i];
        for (int c = 0; c < 3; ++c) md[c] = wt[c] > 0.0 ? -alpha * std::abs(mo[c]) : (wt[c] < 0.0 ? alpha * std::abs(mo[c]) : 0.0);
        mo += md;
      }
      const Vec3 w_new = w_old + (dt / particles.inertia[i]) * mo;  // (A.4.10), (A.4.6)
      if (alpha > 0.0) local.add(-dot(md, 0.5 * (w_old + w_new)) * dt);
      particles.w_prev[i] = w_old;
      particles.w[i] = w_new;
    } else {
      particles.w_prev[i] = w_old;
    }
  }
  acc_.gravity_work += grav;
  acc_.local_damping += local;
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
  ensure_neighbors();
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
    ++made;
  }
  for (; kb < bonds_.size(); ++kb) {
    fresh.a.push_back(bonds_.a[kb]); fresh.b.push_back(bonds_.b[kb]);
    fresh.key.push_back(bonds_.key[kb]); fresh.state.push_back(bonds_.state[kb]);
  }
  if (bond_spec_.parallel) bonds_ = std::move(fresh);
  return made;
}

}  // namespace dem
