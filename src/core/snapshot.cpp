#include "core/snapshot.hpp"

#include <algorithm>
#include <cstring>
#include <fmt/format.h>
#include <numeric>
#include <stdexcept>
#include <type_traits>

namespace dem {
namespace {

// (hi, lo) of each accumulator: gravity, friction, viscous, local damping, bonds released, then each wall.
std::vector<std::int64_t> flatten(const FixedAccumulators& a) {
  std::vector<std::int64_t> v;
  for (const FixedSum* s : {&a.gravity_work, &a.friction, &a.viscous, &a.local_damping, &a.bond_released}) {
    v.push_back(s->hi);
    v.push_back(s->lo);
  }
  for (const FixedSum& w : a.wall_work) { v.push_back(w.hi); v.push_back(w.lo); }
  return v;
}

void unflatten(const std::vector<std::int64_t>& v, FixedAccumulators& a) {
  if (v.size() < 10) return;
  FixedSum* fixed[] = {&a.gravity_work, &a.friction, &a.viscous, &a.local_damping, &a.bond_released};
  for (int k = 0; k < 5; ++k) { fixed[k]->hi = v[2 * k]; fixed[k]->lo = v[2 * k + 1]; }
  a.wall_work.resize((v.size() - 10) / 2);
  for (std::size_t k = 0; k < a.wall_work.size(); ++k) { a.wall_work[k].hi = v[10 + 2 * k]; a.wall_work[k].lo = v[11 + 2 * k]; }
}

// Field-by-field byte stream (no struct padding ever reaches the bytes, so equal states give equal bytes).
class Out {
 public:
  std::vector<std::uint8_t> bytes;
  template <class T>
  void put(const T& v) {
    static_assert(std::is_arithmetic_v<T>);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
  void put(const Vec3& v) { put(v.x); put(v.y); put(v.z); }
  void put(const PairKey& k) { put(k.lo); put(k.hi); }
  void put(const ContactState& s) { put(s.shear_force); put(s.normal_old); put(s.rolling_moment); put(s.flags); }
  void put(const ParallelBondState& s) {
    put(s.normal_force); put(s.shear_force); put(s.twist_moment); put(s.bend_moment); put(s.normal_old);
  }
  void put(const ParticleRecord& r) {
    put(r.gid); put(r.x); put(r.v); put(r.w); put(r.v_prev); put(r.w_prev);
    put(r.radius); put(r.mass); put(r.inertia); put(r.material); put(r.flags);
  }
  template <class T>
  void put_list(const std::vector<T>& v) {
    put(static_cast<std::uint64_t>(v.size()));
    for (const T& x : v) put(x);
  }
};

class In {
 public:
  In(const std::vector<std::uint8_t>& b) : b_(b) {}
  template <class T>
  void get(T& v) {
    static_assert(std::is_arithmetic_v<T>);
    if (pos_ + sizeof(T) > b_.size()) throw std::runtime_error("state record is truncated");
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
  }
  void get(Vec3& v) { get(v.x); get(v.y); get(v.z); }
  void get(PairKey& k) { get(k.lo); get(k.hi); }
  void get(ContactState& s) { get(s.shear_force); get(s.normal_old); get(s.rolling_moment); get(s.flags); }
  void get(ParallelBondState& s) {
    get(s.normal_force); get(s.shear_force); get(s.twist_moment); get(s.bend_moment); get(s.normal_old);
  }
  void get(ParticleRecord& r) {
    get(r.gid); get(r.x); get(r.v); get(r.w); get(r.v_prev); get(r.w_prev);
    get(r.radius); get(r.mass); get(r.inertia); get(r.material); get(r.flags);
  }
  template <class T>
  void get_list(std::vector<T>& v) {
    std::uint64_t n = 0;
    get(n);
    if (n > b_.size()) throw std::runtime_error("state record has an impossible list length");
    v.resize(n);
    for (T& x : v) get(x);
  }
  bool done() const { return pos_ == b_.size(); }

 private:
  const std::vector<std::uint8_t>& b_;
  std::size_t pos_ = 0;
};

template <class K, class... V>
void sort_by_key(std::vector<K>& keys, std::vector<V>&... values) {
  std::vector<std::size_t> idx(keys.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return keys[a] < keys[b]; });
  auto apply = [&](auto& vec) {
    auto old = vec;
    for (std::size_t k = 0; k < idx.size(); ++k) vec[k] = old[idx[k]];
  };
  apply(keys);
  (apply(values), ...);
}

}  // namespace

void add_particle_record(Particles& p, const ParticleRecord& r) {
  const std::size_t k = p.size();
  p.resize(k + 1);
  p.gid[k] = r.gid; p.x[k] = r.x; p.v[k] = r.v; p.w[k] = r.w; p.v_prev[k] = r.v_prev; p.w_prev[k] = r.w_prev;
  p.radius[k] = r.radius; p.mass[k] = r.mass; p.inertia[k] = r.inertia; p.material[k] = r.material; p.flags[k] = r.flags;
  p.n_owned = p.size();
}

Snapshot extract_local(const System& sys) {
  Snapshot s;
  s.time = sys.time();
  s.dt = sys.dt();
  s.counters = sys.counters();
  s.accumulators = flatten(const_cast<System&>(sys).fixed_accumulators());
  // Two numbers per wall, or three with a PI servo anywhere (its integral term): the files of runs without one
  // keep their bytes, and the reader tells the two layouts apart by the count.
  const bool integral = std::any_of(sys.walls.begin(), sys.walls.end(), [](const Wall& w) { return w.spec().servo.integral_time > 0.0; });
  for (const Wall& w : sys.walls) {
    s.wall_servo.push_back(w.servo_offset());
    s.wall_servo.push_back(w.servo_speed());
    if (integral) s.wall_servo.push_back(w.servo_integral());
  }
  const Particles& p = sys.particles;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    s.particles.push_back({p.gid[i], p.x[i], p.v[i], p.w[i], p.v_prev[i], p.w_prev[i], p.radius[i], p.mass[i],
                           p.inertia[i], p.material[i], p.flags[i]});
  std::sort(s.particles.begin(), s.particles.end(), [](const auto& a, const auto& b) { return a.gid < b.gid; });
  const BallPairs& bp = sys.ball_pairs();
  for (std::size_t k = 0; k < bp.size(); ++k)
    if (bp.state[k].active() && bp.a[k] < p.n_owned) {  // pair A owned here: counted by exactly one rank
      s.contact_keys.push_back(bp.key[k]);
      s.contacts.push_back(bp.state[k]);
    }
  const WallPairs& wp = sys.wall_pairs();
  for (std::size_t k = 0; k < wp.size(); ++k)
    if (wp.state[k].active()) {
      s.wall_contact_wall.push_back(wp.wall[k]);
      s.wall_contact_gid.push_back(wp.gid[k]);
      s.wall_contacts.push_back(wp.state[k]);
    }
  const Bonds& b = sys.bonds();
  for (std::size_t k = 0; k < b.size(); ++k)
    if (b.a[k] < p.n_owned) {
      s.bond_keys.push_back(b.key[k]);
      s.bonds.push_back(b.state[k]);
    }
  return s;
}

Snapshot merge_snapshots(const std::vector<Snapshot>& shares) {
  Snapshot m;
  if (shares.empty()) return m;
  m.time = shares[0].time;
  m.dt = shares[0].dt;
  m.counters = shares[0].counters;
  m.accumulators = shares[0].accumulators;
  m.wall_servo = shares[0].wall_servo;  // walls are global: every rank holds the same state
  for (std::size_t r = 1; r < shares.size(); ++r) {
    m.counters.broken_parallel += shares[r].counters.broken_parallel;
    m.counters.broken_contact += shares[r].counters.broken_contact;
  }
  // Accumulators are per-rank partial exact sums: the global value is their fixed-point sum.
  FixedAccumulators total;
  unflatten(m.accumulators, total);
  for (std::size_t r = 1; r < shares.size(); ++r) {
    FixedAccumulators part;
    unflatten(shares[r].accumulators, part);
    total.gravity_work += part.gravity_work; total.friction += part.friction; total.viscous += part.viscous;
    total.local_damping += part.local_damping; total.bond_released += part.bond_released;
    for (std::size_t w = 0; w < total.wall_work.size() && w < part.wall_work.size(); ++w) total.wall_work[w] += part.wall_work[w];
  }
  if (!m.accumulators.empty()) m.accumulators = flatten(total);
  std::vector<std::pair<std::uint32_t, GlobalId>> wkeys;
  for (const Snapshot& s : shares) {
    m.particles.insert(m.particles.end(), s.particles.begin(), s.particles.end());
    m.contact_keys.insert(m.contact_keys.end(), s.contact_keys.begin(), s.contact_keys.end());
    m.contacts.insert(m.contacts.end(), s.contacts.begin(), s.contacts.end());
    for (std::size_t k = 0; k < s.wall_contacts.size(); ++k) wkeys.push_back({s.wall_contact_wall[k], s.wall_contact_gid[k]});
    m.wall_contacts.insert(m.wall_contacts.end(), s.wall_contacts.begin(), s.wall_contacts.end());
    m.bond_keys.insert(m.bond_keys.end(), s.bond_keys.begin(), s.bond_keys.end());
    m.bonds.insert(m.bonds.end(), s.bonds.begin(), s.bonds.end());
  }
  std::sort(m.particles.begin(), m.particles.end(), [](const auto& a, const auto& b) { return a.gid < b.gid; });
  sort_by_key(m.contact_keys, m.contacts);
  sort_by_key(wkeys, m.wall_contacts);
  for (const auto& [w, g] : wkeys) { m.wall_contact_wall.push_back(w); m.wall_contact_gid.push_back(g); }
  sort_by_key(m.bond_keys, m.bonds);
  return m;
}

void restore_scalars(System& sys, const Snapshot& s) {
  sys.set_time(s.time);
  sys.set_dt(s.dt);
  sys.mutable_counters() = s.counters;
  unflatten(s.accumulators, sys.fixed_accumulators());
  const std::size_t per_wall = !sys.walls.empty() && s.wall_servo.size() == 3 * sys.walls.size() ? 3 : 2;
  for (std::size_t w = 0; w < sys.walls.size() && per_wall * w + 1 < s.wall_servo.size(); ++w) {
    sys.walls[w].set_servo_state(s.wall_servo[per_wall * w], s.wall_servo[per_wall * w + 1]);
    sys.walls[w].set_servo_integral(per_wall == 3 ? s.wall_servo[per_wall * w + 2] : 0.0);
  }
}

void restore_histories(System& sys, const Snapshot& s) {
  sys.add_history(s.contact_keys, s.contacts);
  sys.add_wall_history(s.wall_contact_wall, s.wall_contact_gid, s.wall_contacts);
  sys.add_bonds(s.bond_keys, s.bonds);
}

std::vector<std::uint8_t> serialize(const Snapshot& s) {
  Out o;
  o.put(s.time); o.put(s.dt);
  o.put(s.counters.steps); o.put(s.counters.rebuilds); o.put(s.counters.broken_parallel); o.put(s.counters.broken_contact);
  o.put_list(s.accumulators);
  o.put_list(s.wall_servo);
  o.put_list(s.particles);
  o.put_list(s.contact_keys); o.put_list(s.contacts);
  o.put_list(s.wall_contact_wall); o.put_list(s.wall_contact_gid); o.put_list(s.wall_contacts);
  o.put_list(s.bond_keys); o.put_list(s.bonds);
  return std::move(o.bytes);
}

Snapshot deserialize(const std::vector<std::uint8_t>& bytes) {
  Snapshot s;
  In in(bytes);
  in.get(s.time); in.get(s.dt);
  in.get(s.counters.steps); in.get(s.counters.rebuilds); in.get(s.counters.broken_parallel); in.get(s.counters.broken_contact);
  in.get_list(s.accumulators);
  in.get_list(s.wall_servo);
  in.get_list(s.particles);
  in.get_list(s.contact_keys); in.get_list(s.contacts);
  in.get_list(s.wall_contact_wall); in.get_list(s.wall_contact_gid); in.get_list(s.wall_contacts);
  in.get_list(s.bond_keys); in.get_list(s.bonds);
  if (!in.done()) throw std::runtime_error("state record has trailing bytes");
  if (s.contact_keys.size() != s.contacts.size() || s.bond_keys.size() != s.bonds.size() ||
      s.wall_contact_wall.size() != s.wall_contacts.size() || s.wall_contact_gid.size() != s.wall_contacts.size())
    throw std::runtime_error("state record has inconsistent list lengths");
  return s;
}

std::uint64_t hash_bytes(const std::uint8_t* data, std::size_t n) {
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a 64
  for (std::size_t k = 0; k < n; ++k) {
    h ^= data[k];
    h *= 1099511628211ULL;
  }
  return h;
}

std::string digest(const Snapshot& canonical) {
  // The rebuild counter depends on when lists were rebuilt (a restart rebuilds once more), not on the physics.
  Snapshot c = canonical;
  c.counters.rebuilds = 0;
  const std::vector<std::uint8_t> bytes = serialize(c);
  return fmt::format("{:016x}", hash_bytes(bytes.data(), bytes.size()));
}

}  // namespace dem
