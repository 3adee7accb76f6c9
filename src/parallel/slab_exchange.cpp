#include "parallel/slab_exchange.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>

#include "core/snapshot.hpp"

namespace dem {
namespace {

ParticleRecord record_of(const Particles& p, std::size_t i) {
  return {p.gid[i], p.x[i], p.v[i], p.w[i], p.v_prev[i], p.w_prev[i], p.radius[i], p.mass[i], p.inertia[i],
          p.material[i], p.flags[i]};
}

// Segments of a byte exchange, one per source rank.
std::vector<std::vector<std::uint8_t>> split(const std::vector<std::uint8_t>& all, const std::vector<int>& counts) {
  std::vector<std::vector<std::uint8_t>> seg(counts.size());
  std::size_t off = 0;
  for (std::size_t r = 0; r < counts.size(); ++r) {
    seg[r].assign(all.begin() + static_cast<std::ptrdiff_t>(off), all.begin() + static_cast<std::ptrdiff_t>(off + counts[r]));
    off += static_cast<std::size_t>(counts[r]);
  }
  return seg;
}

}  // namespace

SlabExchange::SlabExchange(MPI_Comm comm, SlabLayout layout, double halo) : comm_(comm), layout_(std::move(layout)), halo_(halo) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

bool SlabExchange::any_rank(bool local) {
  int v = local ? 1 : 0, r = 0;
  MPI_Allreduce(&v, &r, 1, MPI_INT, MPI_LOR, comm_);
  return r != 0;
}

void SlabExchange::sum_over_ranks(std::vector<FixedSum>& values) {
  std::vector<std::int64_t> q(2 * values.size()), g(2 * values.size());
  for (std::size_t k = 0; k < values.size(); ++k) { q[2 * k] = values[k].hi; q[2 * k + 1] = values[k].lo; }
  MPI_Allreduce(q.data(), g.data(), static_cast<int>(q.size()), MPI_INT64_T, MPI_SUM, comm_);
  for (std::size_t k = 0; k < values.size(); ++k) {
    values[k] = FixedSum{g[2 * k], g[2 * k + 1]};
    values[k].normalize();
  }
}

double SlabExchange::min_over_ranks(double local) {
  double r = local;
  MPI_Allreduce(&local, &r, 1, MPI_DOUBLE, MPI_MIN, comm_);
  return r;
}

// Sends out[r] to rank r; returns what every rank sent here, concatenated in rank order, and keeps the counts.
static std::vector<std::uint8_t> exchange_bytes(MPI_Comm comm, int size, const std::vector<std::vector<std::uint8_t>>& out,
                                                std::vector<int>& recv_counts) {
  std::vector<int> send_counts(static_cast<std::size_t>(size)), sdispl(static_cast<std::size_t>(size)), rdispl(static_cast<std::size_t>(size));
  recv_counts.assign(static_cast<std::size_t>(size), 0);
  std::vector<std::uint8_t> send;
  for (int r = 0; r < size; ++r) {
    sdispl[static_cast<std::size_t>(r)] = static_cast<int>(send.size());
    send_counts[static_cast<std::size_t>(r)] = static_cast<int>(out[static_cast<std::size_t>(r)].size());
    send.insert(send.end(), out[static_cast<std::size_t>(r)].begin(), out[static_cast<std::size_t>(r)].end());
  }
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, comm);
  int total = 0;
  for (int r = 0; r < size; ++r) { rdispl[static_cast<std::size_t>(r)] = total; total += recv_counts[static_cast<std::size_t>(r)]; }
  std::vector<std::uint8_t> recv(static_cast<std::size_t>(total));
  MPI_Alltoallv(send.data(), send_counts.data(), sdispl.data(), MPI_BYTE, recv.data(), recv_counts.data(), rdispl.data(),
                MPI_BYTE, comm);
  return recv;
}

void SlabExchange::migrate(System& sys) {
  Particles& p = sys.particles;
  p.resize(p.n_owned);  // ghosts are rebuilt below
  const std::size_t n = p.n_owned;
  std::vector<int> dest(n);
  std::vector<std::pair<GlobalId, int>> leaving;
  for (std::size_t i = 0; i < n; ++i) {
    dest[i] = layout_.rank_of(p.x[i].x);
    if (dest[i] != rank_) leaving.push_back({p.gid[i], dest[i]});
  }
  const bool anything = any_rank(!leaving.empty());
  if (!anything) return;
  migrated_ += static_cast<std::int64_t>(leaving.size());
  std::sort(leaving.begin(), leaving.end());
  auto dest_of = [&](GlobalId g) {
    auto it = std::lower_bound(leaving.begin(), leaving.end(), std::pair<GlobalId, int>{g, -1});
    return (it != leaving.end() && it->first == g) ? it->second : -1;
  };
  std::vector<Snapshot> out(static_cast<std::size_t>(size_));
  for (std::size_t i = 0; i < n; ++i)
    if (dest[i] != rank_) out[static_cast<std::size_t>(dest[i])].particles.push_back(record_of(p, i));
  // Every history a leaving ball is part of goes with it.
  const BallPairs& bp = sys.ball_pairs();
  for (std::size_t k = 0; k < bp.size(); ++k) {
    if (!bp.state[k].active()) continue;
    const int dl = dest_of(bp.key[k].lo), dh = dest_of(bp.key[k].hi);
    for (int d : {dl, dh})
      if (d >= 0) {
        out[static_cast<std::size_t>(d)].contact_keys.push_back(bp.key[k]);
        out[static_cast<std::size_t>(d)].contacts.push_back(bp.state[k]);
      }
  }
  const WallPairs& wp = sys.wall_pairs();
  for (std::size_t k = 0; k < wp.size(); ++k) {
    const int d = dest_of(wp.gid[k]);
    if (d < 0 || !wp.state[k].active()) continue;
    Snapshot& o = out[static_cast<std::size_t>(d)];
    o.wall_contact_wall.push_back(wp.wall[k]);
    o.wall_contact_gid.push_back(wp.gid[k]);
    o.wall_contacts.push_back(wp.state[k]);
  }
  const Bonds& b = sys.bonds();
  for (std::size_t k = 0; k < b.size(); ++k) {
    const int dl = dest_of(b.key[k].lo), dh = dest_of(b.key[k].hi);
    for (int d : {dl, dh})
      if (d >= 0) {
        out[static_cast<std::size_t>(d)].bond_keys.push_back(b.key[k]);
        out[static_cast<std::size_t>(d)].bonds.push_back(b.state[k]);
      }
  }
  // Keep the staying balls, in their order.
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < n; ++i)
    if (dest[i] == rank_) keep.push_back(i);
  p.permute(keep);
  p.resize(keep.size());
  p.n_owned = keep.size();

  std::vector<std::vector<std::uint8_t>> bytes(static_cast<std::size_t>(size_));
  for (int r = 0; r < size_; ++r)
    if (r != rank_ && (!out[static_cast<std::size_t>(r)].particles.empty())) bytes[static_cast<std::size_t>(r)] = serialize(out[static_cast<std::size_t>(r)]);
  std::vector<int> counts;
  const double t0 = MPI_Wtime();
  const std::vector<std::uint8_t> recv = exchange_bytes(comm_, size_, bytes, counts);
  comm_seconds_ += MPI_Wtime() - t0;
  const auto segments = split(recv, counts);
  for (const auto& seg : segments) {
    if (seg.empty()) continue;
    const Snapshot in = deserialize(seg);
    for (const ParticleRecord& r : in.particles) add_particle_record(p, r);
    restore_histories(sys, in);
  }
}

void SlabExchange::build_ghosts(System& sys) {
  Particles& p = sys.particles;
  const std::size_t n = p.n_owned;
  send_idx_.assign(static_cast<std::size_t>(size_), {});
  std::vector<Snapshot> out(static_cast<std::size_t>(size_));
  std::vector<int> seen(static_cast<std::size_t>(size_), -1);
  for (std::size_t i = 0; i < n; ++i) {
    const int s0 = layout_.slab_of(p.x[i].x - halo_), s1 = layout_.slab_of(p.x[i].x + halo_);
    for (int s = s0; s <= s1; ++s) {
      const int r = layout_.owner[static_cast<std::size_t>(s)];
      if (r == rank_ || seen[static_cast<std::size_t>(r)] == static_cast<int>(i)) continue;
      seen[static_cast<std::size_t>(r)] = static_cast<int>(i);
      send_idx_[static_cast<std::size_t>(r)].push_back(static_cast<std::uint32_t>(i));
      out[static_cast<std::size_t>(r)].particles.push_back(record_of(p, i));
    }
  }
  std::vector<std::vector<std::uint8_t>> bytes(static_cast<std::size_t>(size_));
  for (int r = 0; r < size_; ++r)
    if (!out[static_cast<std::size_t>(r)].particles.empty()) bytes[static_cast<std::size_t>(r)] = serialize(out[static_cast<std::size_t>(r)]);
  std::vector<int> counts;
  const double t0 = MPI_Wtime();
  const std::vector<std::uint8_t> recv = exchange_bytes(comm_, size_, bytes, counts);
  comm_seconds_ += MPI_Wtime() - t0;
  const auto segments = split(recv, counts);
  recv_count_.assign(static_cast<std::size_t>(size_), 0);
  for (int r = 0; r < size_; ++r) {
    if (segments[static_cast<std::size_t>(r)].empty()) continue;
    const Snapshot in = deserialize(segments[static_cast<std::size_t>(r)]);
    recv_count_[static_cast<std::size_t>(r)] = static_cast<int>(in.particles.size());
    const std::size_t owned = p.n_owned;
    for (const ParticleRecord& rec : in.particles) add_particle_record(p, rec);
    p.n_owned = owned;  // appended as ghosts
  }
  ghosts_ = p.size() - p.n_owned;
}

void SlabExchange::migrate_and_build_ghosts(System& sys) {
  migrate(sys);
  build_ghosts(sys);
}

void SlabExchange::refresh_ghosts(System& sys) {
  Particles& p = sys.particles;
  std::vector<int> scount(static_cast<std::size_t>(size_)), sdispl(static_cast<std::size_t>(size_)),
      rcount(static_cast<std::size_t>(size_)), rdispl(static_cast<std::size_t>(size_));
  std::vector<double> send;
  constexpr int kDoubles = 9;  // x, v, w
  for (int r = 0; r < size_; ++r) {
    sdispl[static_cast<std::size_t>(r)] = static_cast<int>(send.size());
    for (std::uint32_t i : send_idx_[static_cast<std::size_t>(r)]) {
      const Vec3 &x = p.x[i], &v = p.v[i], &w = p.w[i];
      send.insert(send.end(), {x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z});
    }
    scount[static_cast<std::size_t>(r)] = static_cast<int>(send.size()) - sdispl[static_cast<std::size_t>(r)];
  }
  int total = 0;
  for (int r = 0; r < size_; ++r) {
    rcount[static_cast<std::size_t>(r)] = recv_count_[static_cast<std::size_t>(r)] * kDoubles;
    rdispl[static_cast<std::size_t>(r)] = total;
    total += rcount[static_cast<std::size_t>(r)];
  }
  std::vector<double> recv(static_cast<std::size_t>(total));
  const double t0 = MPI_Wtime();
  MPI_Alltoallv(send.data(), scount.data(), sdispl.data(), MPI_DOUBLE, recv.data(), rcount.data(), rdispl.data(),
                MPI_DOUBLE, comm_);
  comm_seconds_ += MPI_Wtime() - t0;
  std::size_t g = p.n_owned;
  for (std::size_t k = 0; k + kDoubles <= recv.size(); k += kDoubles, ++g) {
    p.x[g] = {recv[k], recv[k + 1], recv[k + 2]};
    p.v[g] = {recv[k + 3], recv[k + 4], recv[k + 5]};
    p.w[g] = {recv[k + 6], recv[k + 7], recv[k + 8]};
  }
}

}  // namespace dem
