// The SPH system of a scene (include/sphark/hydro/system.hpp): the state check, the boundaries
// around the pair sums, and the between-step actions.
#include "sphark/hydro/system.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "../boundary/boundary.hpp"
#include "../parallel/domain.hpp"
#include "sphark/boundary/registry.hpp"
#include "pair_loop.hpp"

namespace sphark {

using Clock = std::chrono::steady_clock;

SphSystem::SphSystem(PhysicsParameters params, ParticleConstants constants)
    : SphSystem(std::move(params), std::move(constants), StateLayout{}, Halo{}, {}, {}, {}, 0) {}

SphSystem::SphSystem(PhysicsParameters params, ParticleConstants constants, StateLayout layout, Halo halo,
                     std::vector<ParticleKind> kinds, std::vector<int> owners,
                     std::vector<std::unique_ptr<boundary::Boundary>> boundaries, std::int64_t next_id)
    : params_(std::move(params)),
      particles_(std::move(constants)),
      layout_(layout),
      halo_(std::move(halo)),
      kinds_(std::move(kinds)),
      owners_(std::move(owners)),
      boundaries_(std::move(boundaries)),
      next_id_(next_id) {
  if (particles_.mass.size() != particles_.id.size())
    throw std::invalid_argument("SphSystem: mass and id arrays differ in length");
  if (!(params_.h > 0.0)) throw std::invalid_argument("SphSystem: smoothing length h must be > 0");
  layout_.dimension = params_.dimension;
  layout_.n = particles_.mass.size();
  for (std::size_t k = 0; k < halo_.size(); ++k)
    if (halo_.kind[k] == ParticleKind::morris) morris_halo_.push_back(k);
  layout_.n_wall = morris_halo_.size();
  all_walls_ = morris_halo_;
  layout_.n_alpha = params_.scheme.viscosity_switch ? layout_.n : 0;
  if (params_.scheme.modern() && halo_.size() != 0)
    throw std::invalid_argument("SphSystem: the modern scheme (sph.scheme) does not take wall particles yet");
  halo_drho_.assign(halo_.size(), 0.0);
  halo_dene_.assign(halo_.size(), 0.0);
  pairs_ = hydro::make_pair_loop(params_);
  owned_.assign(boundaries_.size(), {});
  for (std::size_t i = 0; i < owners_.size(); ++i)
    if (owners_[i] >= 0) owned_[static_cast<std::size_t>(owners_[i])].push_back(i);
  update_limit_mask();
}

// Which particles' states bound the step (22)–(24): the gas both criteria; a boundary's own
// particles what the boundary says (Morris walls: (24), their ρ and E evolve; Monaghan walls,
// inflow and buffer particles: nothing, their state is prescribed). Without boundaries every
// particle is gas (no mask).
void SphSystem::update_limit_mask() {
  if (boundaries_.empty()) {
    limit_mask_.clear();
    return;
  }
  limit_mask_.assign(halo_.size() + layout_.n, hydro::limit_both);
  for (const auto& b : boundaries_)
    for (std::size_t k = b->halo_begin(); k < b->halo_end(); ++k) limit_mask_[k] = b->step_criteria();
  for (std::size_t i = 0; i < layout_.n; ++i)
    if (!owners_.empty() && owners_[i] >= 0)
      limit_mask_[halo_.size() + i] = boundaries_[static_cast<std::size_t>(owners_[i])]->step_criteria();
}

SphSystem::~SphSystem() = default;

std::size_t SphSystem::gas_count() const {
  if (kinds_.empty()) return layout_.n;
  return static_cast<std::size_t>(std::count(kinds_.begin(), kinds_.end(), ParticleKind::gas));
}

void SphSystem::set_particles(ParticleConstants c) {
  if (has_boundaries())
    throw std::logic_error("set_particles: the particles of a system with boundaries change only by update_particle_set");
  if (c.mass.size() != c.id.size()) throw std::invalid_argument("set_particles: mass and id arrays differ in length");
  particles_ = std::move(c);
  layout_.n = particles_.mass.size();
  layout_.n_alpha = params_.scheme.viscosity_switch ? layout_.n : 0;
}

RhsTimings SphSystem::timings() const {
  RhsTimings t = pairs_->timings;
  t.total_seconds = other_seconds_;
  return t;
}

void SphSystem::reset_timings() {
  pairs_->timings = {};
  other_seconds_ = 0.0;
}

// A state the equations cannot take (SUNDIALS: recoverable, > 0). The Morris wall particles
// come first, then the state's particles, in the order of the pair sums; the lowest index is
// reported, so the message does not depend on the thread count.
int SphSystem::check_state(double t, const double* y) {
  const ConstStateView v(y, layout_);
  const int D = params_.dimension;
  for (std::size_t k = 0; k < layout_.n_wall; ++k) {
    const double rho = v.wall_rho(k), ene = v.wall_e(k);
    if (rho > 0.0 && ene >= 0.0 && std::isfinite(rho) && std::isfinite(ene)) continue;
    std::string why = !(rho > 0.0) ? "density " + std::to_string(rho) + " <= 0"
                                   : "internal energy " + std::to_string(ene) + " < 0";
    if (!std::isfinite(rho) || !std::isfinite(ene)) why = "non-finite density or energy";
    failure_ = RhsFailure{t, halo_.id[morris_halo_[k]], why + " (Morris wall particle)"};
    failure_order_ = static_cast<long long>(morris_halo_[k]);
    return 1;
  }
  const std::size_t n = layout_.n;
  const std::size_t n_all = n + halo_.size();
  const int nthreads = n_all < 4096 ? 1 : threads_ > 0 ? threads_ : omp_get_max_threads();
  const double* pos = v.positions().data();
  const double* vel = v.velocities().data();
  const double* rho = v.densities().data();
  const double* ene = v.energies().data();
  // The common case first, in passes that vectorise: min ρ > 0, min E ≥ 0, and Σ 0·x over
  // every value is 0 exactly unless some value is infinite or NaN (0·±inf and 0·NaN are NaN).
  double min_rho = std::numeric_limits<double>::infinity(), min_e = min_rho, zero = 0.0;
  const std::size_t nd = n * std::size_t(D);
#pragma omp parallel num_threads(nthreads)
  {
#pragma omp for simd reduction(min : min_rho, min_e) reduction(+ : zero) schedule(static) nowait
    for (std::size_t i = 0; i < n; ++i) {
      min_rho = std::min(min_rho, rho[i]);
      min_e = std::min(min_e, ene[i]);
      zero += 0.0 * rho[i] + 0.0 * ene[i];
    }
#pragma omp for simd reduction(+ : zero) schedule(static)
    for (std::size_t i = 0; i < nd; ++i) zero += 0.0 * pos[i] + 0.0 * vel[i];
  }
  // The switch's α: finite and ≥ 0 (it relaxes towards α_min > 0 and grows towards α_max).
  for (std::size_t i = 0; i < layout_.n_alpha; ++i) {
    const double a = v.alpha(i);
    if (a >= 0.0 && std::isfinite(a)) continue;
    failure_ = RhsFailure{t, particles_.id[i], "viscosity switch alpha " + std::to_string(a) + " (must be finite and >= 0)"};
    failure_order_ = -1;
    return 1;
  }
  if (min_rho > 0.0 && min_e >= 0.0 && zero == 0.0) return 0;
  // Some particle is bad: the lowest index, and why.
  std::size_t bad = n;
#pragma omp parallel for num_threads(nthreads) reduction(min : bad) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    bool ok = rho[i] > 0.0 && ene[i] >= 0.0 && std::isfinite(rho[i]) && std::isfinite(ene[i]);
    for (int d = 0; d < D; ++d) ok = ok && std::isfinite(pos[i * D + d]) && std::isfinite(vel[i * D + d]);
    if (!ok && i < bad) bad = i;
  }
  if (bad < n) {
    std::string why = !(rho[bad] > 0.0)   ? "density " + std::to_string(rho[bad]) + " <= 0"
                      : !(ene[bad] >= 0.0) ? "internal energy " + std::to_string(ene[bad]) + " < 0"
                                           : "non-finite position, velocity, density or energy";
    if (!std::isfinite(rho[bad]) || !std::isfinite(ene[bad])) why = "non-finite density or energy";
    failure_ = RhsFailure{t, particles_.id[bad], why};
    failure_order_ = static_cast<long long>(halo_.size()) + (keys_.empty() ? particles_.id[bad] : keys_[bad]);
    return 1;
  }
  return 0;
}

int SphSystem::evaluate(double t, const double* y, double* ydot) {
  if (domain_) return evaluate_distributed(t, y, ydot);
  const auto t0 = Clock::now();
  if (const int flag = check_state(t, y); flag != 0) return flag;
  const ConstStateView v(y, layout_);
  const StateView dv(ydot, layout_);
  for (std::size_t k = 0; k < morris_halo_.size(); ++k) {
    halo_.density[morris_halo_[k]] = v.wall_rho(k);
    halo_.energy[morris_halo_[k]] = v.wall_e(k);
  }
  StepLimits limits;
  touched_.clear();
  boundary::Evaluation ev{params_, v, kinds_, particles_.mass, {}, halo_, dv, limits, touched_, nullptr, {}, {}};
  each_boundary(ev, &boundary::Boundary::prepare);

  hydro::PairInput in = halo_input();
  in.n = layout_.n;
  in.position = v.positions().data();
  in.velocity = v.velocities().data();
  in.density = v.densities().data();
  in.energy = v.energies().data();
  in.mass = particles_.mass.data();
  in.limit_mask = limit_mask_.empty() ? nullptr : limit_mask_.data();
  in.alpha = layout_.n_alpha ? v.alphas().data() : nullptr;
  hydro::PairOutput out;
  out.dposition = dv.positions().data();
  out.dvelocity = dv.velocities().data();
  out.ddensity = dv.densities().data();
  out.denergy = dv.energies().data();
  out.halo_ddensity = halo_drho_.data();
  out.halo_denergy = halo_dene_.data();
  out.dalpha = layout_.n_alpha ? dv.alphas().data() : nullptr;
  try {
    pairs_->evaluate(in, out, threads_);
  } catch (const std::invalid_argument& e) {
    // A state the neighbour search cannot take (the modern scheme: h grown beyond a third of
    // a periodic axis): unrecoverable, with the reason (no single particle is at fault).
    failure_ = RhsFailure{t, -1, e.what()};
    return -1;
  }
  limits = out.limits;

  // The Morris particles' ρ and E evolve by (7)–(8): their sums go to the state's wall block.
  for (std::size_t k = 0; k < morris_halo_.size(); ++k) {
    dv.wall_rho(k) = halo_drho_[morris_halo_[k]];
    dv.wall_e(k) = halo_dene_[morris_halo_[k]];
  }
  each_boundary(ev, &boundary::Boundary::apply);
  limit_touched(dv, limits);

  limits_ = limits;
  failure_.reset();
  ++evaluations_;
  other_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
  return 0;
}

namespace {
// The state of gas particles p (a gas-only layout: no wall block, no α).
std::vector<double> state_of(const parallel::LocalParticles& p, int D) {
  const StateLayout l{D, p.size(), 0};
  std::vector<double> y(l.size());
  const StateView w(y.data(), l);
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (int d = 0; d < D; ++d) {
      w.x(i, d) = p.position[i * D + d];
      w.u(i, d) = p.velocity[i * D + d];
    }
    w.rho(i) = p.density[i];
    w.e(i) = p.energy[i];
  }
  return y;
}
}  // namespace

// The Rhs of a decomposed system (src/parallel/domain.hpp): this rank's particles in place and
// the halo copies of the others' as a read-only block, each keyed by its serial index, on the
// grid of all ranks' particles; the derivatives of its own, and the step limits and any refusal
// agreed by every rank.
int SphSystem::evaluate_distributed(double t, const double* y, double* ydot) {
  const auto t0 = Clock::now();
  failure_order_ = -1;
  const int checked = check_state(t, y);
  const std::size_t nh = halo_.size();
  const ConstStateView v(y, layout_);
  const StateView dv(ydot, layout_);
  // The Morris walls this rank owns: their ρ and E (the state's), and the points whose
  // neighbourhoods their sums and mirror values read (the halo covers them).
  reach_.clear();
  for (std::size_t k = 0; k < morris_halo_.size(); ++k) {
    halo_.density[morris_halo_[k]] = v.wall_rho(k);
    halo_.energy[morris_halo_[k]] = v.wall_e(k);
    reach_.push_back(halo_.position[morris_halo_[k] * params_.dimension + domain_->axis()]);
  }
  for (const auto& b : boundaries_) b->reach(halo_, halo_owned_, domain_->axis(), reach_);
  // Every rank's check of its state agreed on, then the halo (one collective and the exchange).
  if (const int flag = domain_->exchange(local_particles(y), halo_.position.data(), nh, reach_, checked, failure_,
                                         checked ? failure_order_ : -1);
      flag != 0)
    return flag;
  const parallel::Domain::Combined& c = domain_->combined();
  const auto t_work = Clock::now();
  StepLimits limits;
  touched_.clear();
  const parallel::LocalParticles& cp = c.copies;
  const boundary::GasCopies gas_copies{cp.position.data(), cp.velocity.data(), cp.density.data(), cp.mass.data(),
                                       cp.key.data(), cp.size()};
  boundary::Evaluation ev{params_, v, kinds_, particles_.mass, {}, halo_, dv, limits, touched_,
                          &gas_copies, keys_, halo_owned_};
  each_boundary(ev, &boundary::Boundary::prepare);
  double shared = 0.0;  // seconds in share_walls: communication, with its waits, not work
  if (!all_walls_.empty()) {
    const auto t_share = Clock::now();
    share_walls();
    shared = std::chrono::duration<double>(Clock::now() - t_share).count();
    domain_->add_communication(shared);
  }
  // The read-only block: the walls (the same on every rank), then the other ranks' copies; the
  // state block: this rank's particles, read and written in place. Each particle's key is its
  // index in the serial run's sums — the walls' own, then the wall count plus its key (its
  // serial state index) — so every cell lists its particles in the serial order.
  const std::size_t nc = cp.size(), n = layout_.n, nb = nh + nc;
  auto block = [&](std::vector<double>& out, const std::vector<double>& walls, const std::vector<double>& copies) {
    out.resize(walls.size() + copies.size());
    std::copy(walls.begin(), walls.end(), out.begin());
    std::copy(copies.begin(), copies.end(), out.begin() + static_cast<std::ptrdiff_t>(walls.size()));
  };
  block(b_position_, halo_.position, cp.position);
  block(b_velocity_, halo_.velocity, cp.velocity);
  block(b_density_, halo_.density, cp.density);
  block(b_energy_, halo_.energy, cp.energy);
  block(b_mass_, halo_.mass, cp.mass);
  key_.resize(nb + n);
  mask_.resize(nb + n);
  for (std::size_t k = 0; k < nh; ++k) {
    key_[k] = static_cast<std::int64_t>(k);
    // The walls' criteria (update_limit_mask); a Morris wall's only where it is owned (its sums
    // are whole there).
    mask_[k] = halo_.kind[k] == ParticleKind::morris && !halo_owned_[k] ? std::uint8_t{hydro::limit_none} : limit_mask_[k];
  }
  for (std::size_t j = 0; j < nc; ++j) {
    key_[nh + j] = static_cast<std::int64_t>(nh) + cp.key[j];
    mask_[nh + j] = hydro::limit_none;  // a copy's sums lack its own neighbours: its rank's limits count
  }
  for (std::size_t i = 0; i < n; ++i) {
    key_[nb + i] = static_cast<std::int64_t>(nh) + keys_[i];
    // The criteria of the particle's kind (update_limit_mask: inflow and buffer particles none).
    mask_[nb + i] = limit_mask_.empty() ? std::uint8_t{hydro::limit_both} : limit_mask_[nh + i];
  }
  hydro::PairInput in;
  in.n_halo = nb;
  in.halo_position = b_position_.data();
  in.halo_velocity = b_velocity_.data();
  in.halo_density = b_density_.data();
  in.halo_energy = b_energy_.data();
  in.halo_mass = b_mass_.data();
  in.n = n;
  in.position = v.positions().data();
  in.velocity = v.velocities().data();
  in.density = v.densities().data();
  in.energy = v.energies().data();
  in.mass = particles_.mass.data();
  in.limit_mask = mask_.data();
  in.order_key = key_.data();
  in.global_extent = true;
  in.extent_lo = c.extent_lo;
  in.extent_hi = c.extent_hi;
  in.extent_n = c.extent_n;
  hydro::PairOutput out;
  out.dposition = dv.positions().data();
  out.dvelocity = dv.velocities().data();
  out.ddensity = dv.densities().data();
  out.denergy = dv.energies().data();
  if (!morris_halo_.empty()) {  // the sums of the walls this rank owns
    halo_drho_.resize(nb);
    halo_dene_.resize(nb);
    out.halo_ddensity = halo_drho_.data();
    out.halo_denergy = halo_dene_.data();
  }
  int flag = 0;
  try {
    pairs_->evaluate(in, out, threads_);
  } catch (const std::exception& e) {
    failure_ = RhsFailure{t, -1, e.what()};
    flag = -1;
  }
  domain_->add_work(std::chrono::duration<double>(Clock::now() - t_work).count() - shared);
  // The Morris walls' ρ and E by (7)–(8); the walls' laws on this rank's gas (the repulsion
  // (25) of Monaghan walls); then, in one collective, any rank's failure agreed on and
  // (22)–(24) over every rank's particles: minima, exact in any order.
  if (flag == 0) {
    for (std::size_t k = 0; k < morris_halo_.size(); ++k) {
      dv.wall_rho(k) = halo_drho_[morris_halo_[k]];
      dv.wall_e(k) = halo_dene_[morris_halo_[k]];
    }
    limits = out.limits;
    each_boundary(ev, &boundary::Boundary::apply);
    limit_touched(dv, limits);
  }
  if ((flag = domain_->finish(flag, failure_, limits)) != 0) return flag;
  limits_ = limits;
  failure_.reset();
  ++evaluations_;
  other_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
  return 0;
}

// Every rank's owned Morris walls' ρ, E, and the velocity and mass their prepare gave them, to
// every rank (the walls of other ranks in this rank's sums).
void SphSystem::share_walls() {
  const int D = params_.dimension;
  const std::size_t rs = 3 + static_cast<std::size_t>(D);
  wall_share_.clear();
  for (const std::size_t w : morris_halo_) {
    wall_share_.push_back(halo_.density[w]);
    wall_share_.push_back(halo_.energy[w]);
    wall_share_.push_back(halo_.mass[w]);
    for (int d = 0; d < D; ++d) wall_share_.push_back(halo_.velocity[w * D + d]);
  }
  const std::vector<double> all = domain_->all_gather(wall_share_);
  std::size_t r = 0;
  for (const auto& walls : walls_of_rank_)
    for (const std::size_t k : walls) {
      const std::size_t w = all_walls_[k];
      halo_.density[w] = all[r];
      halo_.energy[w] = all[r + 1];
      halo_.mass[w] = all[r + 2];
      for (int d = 0; d < D; ++d) halo_.velocity[w * D + d] = all[r + 3 + d];
      r += rs;
    }
}

// The Morris walls' owners after the cuts (the rank whose slab holds the wall): this rank's
// wall block and which halo particles it owns.
void SphSystem::own_walls() {
  const int D = params_.dimension, P = domain_->communicator().size();
  walls_of_rank_.assign(static_cast<std::size_t>(P), {});
  morris_halo_.clear();
  halo_owned_.assign(halo_.size(), 0);
  for (std::size_t k = 0; k < all_walls_.size(); ++k) {
    const std::size_t w = all_walls_[k];
    const int q = domain_->owner(halo_.position[w * D + domain_->axis()]);
    walls_of_rank_[static_cast<std::size_t>(q)].push_back(k);
    if (q == domain_->communicator().rank()) {
      morris_halo_.push_back(w);
      halo_owned_[w] = 1;
    }
  }
  layout_.n_wall = morris_halo_.size();
}

// Every Morris wall's ρ (the first total_wall_count() values) and E (the next), in the serial
// block's order, on every rank, from the ranks' wall blocks of y.
std::vector<double> SphSystem::walls_everywhere(const double* y) const {
  const ConstStateView v(y, layout_);
  std::vector<double> mine;
  for (std::size_t k = 0; k < layout_.n_wall; ++k) {
    mine.push_back(v.wall_rho(k));
    mine.push_back(v.wall_e(k));
  }
  const std::vector<double> all = domain_->all_gather(mine);
  const std::size_t W = all_walls_.size();
  std::vector<double> walls(2 * W);
  std::size_t r = 0;
  for (const auto& ws : walls_of_rank_)
    for (const std::size_t k : ws) {
      walls[k] = all[r++];
      walls[W + k] = all[r++];
    }
  return walls;
}

parallel::ParticleView SphSystem::local_particles(const double* y) const {
  const ConstStateView v(y, layout_);
  return parallel::ParticleView{v.positions().data(),
                                v.velocities().data(),
                                v.densities().data(),
                                v.energies().data(),
                                particles_.mass.data(),
                                keys_.data(),
                                particles_.id.data(),
                                tags_.empty() ? nullptr : tags_.data(),
                                layout_.n};
}

namespace {
// A particle's kind and owning boundary as the decomposition carries them (LocalParticles::tag).
std::int32_t tag_of(ParticleKind kind, int owner) { return static_cast<std::int32_t>(kind) | (owner + 1) << 8; }
ParticleKind kind_of(std::int32_t tag) { return static_cast<ParticleKind>(tag & 0xff); }
int owner_of(std::int32_t tag) { return (tag >> 8) - 1; }
// The first provisional id of a decomposed update_particle_set (renumber replaces them; real ids
// never come near 2^62).
constexpr std::int64_t provisional_id = std::int64_t{1} << 62;
}  // namespace

// The decomposition's tags of this rank's particles (kinds_ and owners_), for local_particles.
void SphSystem::retag() {
  tags_.resize(layout_.n);
  for (std::size_t i = 0; i < layout_.n; ++i)
    tags_[i] = kinds_.empty() ? tag_of(ParticleKind::gas, -1) : tag_of(kinds_[i], owners_[i]);
}

// This rank's particles become `p` (their keys, kinds and owners with them), and its Morris
// walls those its slab holds (`walls`: every wall's ρ then E); returns their state.
std::vector<double> SphSystem::adopt(const parallel::LocalParticles& p, std::span<const double> walls) {
  const int D = params_.dimension;
  particles_.mass = p.mass;
  particles_.id = p.id;
  keys_ = p.key;
  tags_ = p.tag;
  kinds_.resize(p.size());
  owners_.resize(p.size());
  for (auto& o : owned_) o.clear();
  for (std::size_t i = 0; i < p.size(); ++i) {
    kinds_[i] = kind_of(p.tag[i]);
    owners_[i] = owner_of(p.tag[i]);
    if (owners_[i] >= 0) owned_[static_cast<std::size_t>(owners_[i])].push_back(i);
  }
  layout_.n = p.size();
  own_walls();
  update_limit_mask();
  std::vector<double> y = state_of(p, D);  // the gas; then the wall block
  const std::size_t W = all_walls_.size();
  y.resize(layout_.size());
  const StateView w(y.data(), layout_);
  for (std::size_t k = 0; k < morris_halo_.size(); ++k) {
    const std::size_t g = walls_of_rank_[static_cast<std::size_t>(domain_->communicator().rank())][k];
    w.wall_rho(k) = walls[g];
    w.wall_e(k) = walls[W + g];
  }
  return y;
}

std::vector<double> SphSystem::distribute(const parallel::Communicator& comm, std::span<const double> y) {
  // Monaghan walls: their particles are fixed and read-only (every rank keeps them all) and
  // their repulsion acts on each rank's own gas. Morris walls: every rank holds their positions,
  // each wall's ρ and E are its owner's (own_walls). Inflow and buffer particles are in the
  // state: they travel with the gas, their kind and owner with them (tags), and the flow
  // boundaries act on each rank's particles between steps (update_particle_set).
  if (params_.scheme.modern() || layout_.n_alpha != 0)
    throw std::invalid_argument("runs on more than one rank take the paper's scheme only so far (issue 13): "
                                "set sph.scheme = \"paper\" or run on one rank");
  if (y.size() != layout_.size())
    throw std::invalid_argument("distribute: the state has " + std::to_string(y.size()) + " values, the system " +
                                std::to_string(layout_.size()));
  const ConstStateView v(y.data(), layout_);
  std::vector<double> walls(v.wall_densities().begin(), v.wall_densities().end());
  walls.insert(walls.end(), v.wall_energies().begin(), v.wall_energies().end());
  domain_ = std::make_unique<parallel::Domain>(comm, params_.dimension, params_.wraps, params_.domain_min,
                                               params_.domain_max, params_.support_radius());
  keys_.resize(layout_.n);  // the serial state index
  std::iota(keys_.begin(), keys_.end(), std::int64_t{0});
  retag();
  return adopt(domain_->decompose(local_particles(y.data())), walls);
}

std::optional<std::vector<double>> SphSystem::migrate(std::span<const double> y) {
  if (!domain_) return std::nullopt;
  auto next = domain_->migrate(local_particles(y.data()));
  if (!next) return std::nullopt;
  // The cuts may have moved: the walls go to their slabs' ranks too.
  const std::vector<double> walls = all_walls_.empty() ? std::vector<double>{} : walls_everywhere(y.data());
  return adopt(*next, walls);
}

SphSystem::OutputBlock SphSystem::output_block(std::span<const double> y) const {
  if (!domain_) return {particle_set(), std::vector<double>(y.begin(), y.end()), 0, layout_.n_wall};
  const parallel::LocalParticles block = domain_->key_block(local_particles(y.data()));
  OutputBlock out;
  out.state = state_of(block, params_.dimension);
  if (!all_walls_.empty()) {  // the layout's wall block: every wall's ρ, then E
    const std::vector<double> walls = walls_everywhere(y.data());
    if (domain_->communicator().is_root()) {
      out.state.insert(out.state.end(), walls.begin(), walls.end());
      out.walls = all_walls_.size();
    }
  }
  if (block.size() > 0) out.first_key = static_cast<std::size_t>(block.key[0]);
  // The serial run's particle set: these particles' constants, kinds and owners in key order.
  out.set = particle_set();
  out.set.constants = ParticleConstants{block.mass, block.id};
  out.set.kinds.resize(block.size());
  out.set.owners.resize(block.size());
  for (std::size_t i = 0; i < block.size(); ++i) {
    out.set.kinds[i] = kind_of(block.tag[i]);
    out.set.owners[i] = owner_of(block.tag[i]);
  }
  return out;
}

// prepare or apply of every boundary, each with the state particles it owns.
void SphSystem::each_boundary(boundary::Evaluation& ev, void (boundary::Boundary::*hook)(boundary::Evaluation&)) {
  for (std::size_t b = 0; b < boundaries_.size(); ++b) {
    ev.owned = owned_[b];
    (boundaries_[b].get()->*hook)(ev);
  }
}

// The pair sums' input of the read-only particles (walls), which come first.
hydro::PairInput SphSystem::halo_input() const {
  hydro::PairInput in;
  in.n_halo = halo_.size();
  in.halo_position = halo_.position.data();
  in.halo_velocity = halo_.velocity.data();
  in.halo_density = halo_.density.data();
  in.halo_energy = halo_.energy.data();
  in.halo_mass = halo_.mass.data();
  return in;
}

// (23) again for the gas particles a boundary force acted on (touched_).
void SphSystem::limit_touched(const StateView& dv, StepLimits& limits) const {
  const int D = params_.dimension;
  for (std::size_t i : touched_) {
    double a2 = 0.0;
    for (int d = 0; d < D; ++d) a2 += dv.u(i, d) * dv.u(i, d);
    if (a2 > 0.0) limits.force_dt = std::min(limits.force_dt, std::sqrt(params_.h / std::sqrt(a2)));
  }
}

bool SphSystem::has_particle_actions() const {
  for (const auto& b : boundaries_)
    if (b->changes_particle_set()) return true;
  return false;
}

std::optional<std::vector<double>> SphSystem::update_particle_set(double, std::span<const double> y) {
  if (!has_particle_actions()) return std::nullopt;
  if (y.size() != layout_.size())
    throw std::invalid_argument("update_particle_set: the state has " + std::to_string(y.size()) +
                                " values, the system " + std::to_string(layout_.size()));
  const ConstStateView v(y.data(), layout_);
  const int D = params_.dimension;
  auto gas_action = [&](const double* x) -> boundary::Boundary* {
    for (const auto& b : boundaries_)
      if (b->changes_particle_set() && b->acts_on_gas(x)) return b.get();
    return nullptr;
  };
  auto acts = [&](std::size_t i) {
    const double* x = v.position(i);
    return owners_[i] >= 0 ? boundaries_[static_cast<std::size_t>(owners_[i])]->acts_on_own(x)
                           : kinds_[i] == ParticleKind::gas && gas_action(x) != nullptr;
  };
  // Quick scan: does any particle need an action? (On several ranks: any rank's, below.)
  bool act = false;
  for (std::size_t i = 0; i < layout_.n && !act; ++i) act = acts(i);
  if (!act && !domain_) return std::nullopt;

  // On several ranks a new particle's id is not known here: it is the serial run's, which
  // numbers the new ones in state order over every rank. They are given provisional ids from
  // `provisional_id` on, and each particle an action took (an event) is recorded — its key, how
  // many particles replace it, how many ids they took — for the renumbering below.
  std::int64_t local_id = provisional_id;
  std::int64_t& next_id = domain_ ? local_id : next_id_;
  std::vector<double> events;  // (key, outputs, ids, index) per event, as doubles (exact below 2^53)
  std::vector<boundary::ParticleRecord> next;
  auto act_on_all = [&] {  // next (and the events) from every particle of this rank
    next.reserve(layout_.n + 16);
    for (std::size_t i = 0; i < layout_.n; ++i) {
      boundary::ParticleRecord p;
      for (int d = 0; d < D; ++d) {
        p.x[d] = v.x(i, d);
        p.u[d] = v.u(i, d);
      }
      p.rho = v.rho(i);
      p.e = v.e(i);
      p.m = particles_.mass[i];
      p.id = particles_.id[i];
      p.kind = kinds_[i];
      p.owner = owners_[i];
      const std::size_t first = next.size();
      const std::int64_t ids = next_id;
      if (!act || !acts(i)) {
        next.push_back(p);
        continue;
      }
      if (p.owner >= 0) boundaries_[static_cast<std::size_t>(p.owner)]->act_on_own(p, next, next_id);
      else gas_action(p.x.data())->act_on_gas(p, next, next_id);
      if (domain_)
        events.insert(events.end(), {double(keys_[i]), double(next.size() - first), double(next_id - ids), double(i)});
    }
  };
  if (act) act_on_all();
  std::vector<std::int64_t> keys;
  if (domain_) {
    const std::vector<double> all = domain_->all_gather(events);  // one collective when none
    if (all.empty()) return std::nullopt;  // no rank's particle needs an action
    if (!act) act_on_all();  // this rank's particles stay; their keys move
    renumber(all, events, next, keys);
  }
  const std::vector<double> walls_rho(v.wall_densities().begin(), v.wall_densities().end());
  const std::vector<double> walls_e(v.wall_energies().begin(), v.wall_energies().end());
  rebuild(next);
  if (domain_) {
    keys_ = std::move(keys);
    retag();
  }
  std::vector<double> out(layout_.size());
  StateView w(out.data(), layout_);
  for (std::size_t i = 0; i < next.size(); ++i) {
    for (int d = 0; d < D; ++d) {
      w.x(i, d) = next[i].x[d];
      w.u(i, d) = next[i].u[d];
    }
    w.rho(i) = next[i].rho;
    w.e(i) = next[i].e;
  }
  std::copy(walls_rho.begin(), walls_rho.end(), w.wall_densities().begin());
  std::copy(walls_e.begin(), walls_e.end(), w.wall_energies().begin());
  return out;
}

// A decomposed update_particle_set's renumbering: `all` holds every rank's events (key, outputs
// c, ids taken, index on its rank), `events` this rank's. The serial run's next state lists,
// for each particle in key order, what replaced it, so a particle of old key k that no action
// took gets k plus Σ (c − 1) over the events of smaller keys, and the j-th particle replacing
// an event's gets that plus j; the serial run takes new ids in the same order, so an event's
// new ids follow next_id_ plus the ids every event of smaller key took. `keys` gets the keys of
// `next` (this rank's new particles, in key order), whose provisional ids become the serial ones.
void SphSystem::renumber(const std::vector<double>& all, const std::vector<double>& events,
                         std::vector<boundary::ParticleRecord>& next, std::vector<std::int64_t>& keys) {
  constexpr std::size_t stride = 4;
  const std::size_t m = all.size() / stride;
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return all[a * stride] < all[b * stride]; });
  // Per event in key order: its key; the keys' shift and the ids taken by the events before it.
  std::vector<std::int64_t> event_key(m), shift(m + 1, 0), ids_before(m + 1, 0);
  for (std::size_t r = 0; r < m; ++r) {
    const double* e = &all[order[r] * stride];
    event_key[r] = static_cast<std::int64_t>(e[0]);
    shift[r + 1] = shift[r] + static_cast<std::int64_t>(e[1]) - 1;
    ids_before[r + 1] = ids_before[r] + static_cast<std::int64_t>(e[2]);
  }
  keys.resize(next.size());
  std::size_t i = 0, ev = 0;    // the next particle of `next`, this rank's next event
  std::int64_t provisional_seen = 0;  // provisional ids this rank's earlier events took
  for (std::size_t old = 0; old < layout_.n; ++old) {
    // The events of keys below this one, and so its new key.
    const auto r = static_cast<std::size_t>(std::lower_bound(event_key.begin(), event_key.end(), keys_[old]) -
                                            event_key.begin());
    const std::int64_t k = keys_[old] + shift[r];
    if (ev * stride >= events.size() || static_cast<std::size_t>(events[ev * stride + 3]) != old) {
      keys[i++] = k;  // no action took it
      continue;
    }
    const auto c = static_cast<std::size_t>(events[ev * stride + 1]);
    for (std::size_t j = 0; j < c; ++j, ++i) {
      keys[i] = k + static_cast<std::int64_t>(j);
      if (next[i].id >= provisional_id)
        next[i].id = next_id_ + ids_before[r] + (next[i].id - provisional_id - provisional_seen);
    }
    provisional_seen += static_cast<std::int64_t>(events[ev * stride + 2]);
    ++ev;
  }
  next_id_ += ids_before[m];
}

// "x_min (inflow)": boundary b's side and kind, for messages.
std::string SphSystem::side_name(std::size_t b) const {
  const auto& k = *boundaries_[b];
  return std::string(1, "xyz"[k.axis()]) + (k.side() == 0 ? "_min" : "_max") + " (" +
         std::string(boundary_info(k.kind()).name) + ")";
}

ParticleSet SphSystem::particle_set() const {
  ParticleSet s;
  s.constants = particles_;
  s.kinds = kinds_;
  s.owners = owners_;
  s.next_id = next_id_;
  for (const auto& b : boundaries_) {
    ParticleSet::Side side{b->kind(), b->axis(), b->side(), {}};
    b->save(side.saved);
    s.sides.push_back(std::move(side));
  }
  return s;
}

void SphSystem::restore_particle_set(const ParticleSet& s) {
  const std::size_t n = s.constants.mass.size();
  if (s.constants.id.size() != n || s.kinds.size() != n || s.owners.size() != n)
    throw std::invalid_argument("the particle set's masses, ids, kinds and owners differ in length");
  if (s.sides.size() != boundaries_.size())
    throw std::invalid_argument(std::to_string(s.sides.size()) + " boundary sides saved, the case has " +
                                std::to_string(boundaries_.size()));
  // What each boundary's own particles are (those of the set-up; a kind that owns none has
  // no entry): a saved particle must belong to a boundary with particles of its kind.
  std::vector<ParticleKind> owns(boundaries_.size(), ParticleKind::gas);
  for (std::size_t i = 0; i < owners_.size(); ++i)
    if (owners_[i] >= 0) owns[static_cast<std::size_t>(owners_[i])] = kinds_[i];
  for (std::size_t b = 0; b < boundaries_.size(); ++b) {
    const auto& side = s.sides[b];
    if (side.kind != boundaries_[b]->kind() || side.axis != boundaries_[b]->axis() || side.side != boundaries_[b]->side())
      throw std::invalid_argument("boundary " + side_name(b) + " of the file is not the case's");
  }
  for (std::size_t i = 0; i < n; ++i) {
    const int o = s.owners[i];
    const bool gas = s.kinds[i] == ParticleKind::gas;
    if (gas ? o != -1 : (o < 0 || o >= static_cast<int>(owns.size()) || owns[static_cast<std::size_t>(o)] != s.kinds[i]))
      throw std::invalid_argument("particle id " + std::to_string(s.constants.id[i]) +
                                  ": its kind and owner are not those of a particle of the case's boundaries");
  }
  for (std::size_t b = 0; b < boundaries_.size(); ++b) {
    try {
      boundaries_[b]->restore(s.sides[b].saved);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("boundary " + side_name(b) + ": " + e.what());
    }
  }
  std::vector<boundary::ParticleRecord> ps(n);
  for (std::size_t i = 0; i < n; ++i) {
    ps[i].m = s.constants.mass[i];
    ps[i].id = s.constants.id[i];
    ps[i].kind = s.kinds[i];
    ps[i].owner = s.owners[i];
  }
  rebuild(ps);
  next_id_ = s.next_id;
}

void SphSystem::rebuild(const std::vector<boundary::ParticleRecord>& ps) {
  particles_.mass.resize(ps.size());
  particles_.id.resize(ps.size());
  kinds_.resize(ps.size());
  owners_.resize(ps.size());
  for (auto& o : owned_) o.clear();
  for (std::size_t i = 0; i < ps.size(); ++i) {
    particles_.mass[i] = ps[i].m;
    particles_.id[i] = ps[i].id;
    kinds_[i] = ps[i].kind;
    owners_[i] = ps[i].owner;
    if (ps[i].owner >= 0) owned_[static_cast<std::size_t>(ps[i].owner)].push_back(i);
  }
  layout_.n = ps.size();
  layout_.n_alpha = params_.scheme.viscosity_switch ? layout_.n : 0;
  update_limit_mask();
}

std::unique_ptr<SphSystem> make_system(PhysicsParameters params, ParticleConstants constants) {
  return std::make_unique<SphSystem>(std::move(params), std::move(constants));
}

}  // namespace sphark
