// Set-up: from a Scene to the particles and the initial ODE state.
//
// Lattice and masses: equal-mass particles. With M the total gas mass of the regions and
// N = particles.count, every particle has (nominally) the mass m = M / N, so a region of
// density ρ has the lattice spacing
//   Δx_region = (m / ρ)^(1/D),
// with n_a = round(L_a / Δx_region) particles along each axis a (so its lattice fits the box
// exactly, spacing L_a / n_a) at the cell centres min + (i + ½) L_a / n_a. In 1D the counts
// are rounded by largest remainder so that they add up to N exactly; in 2D and 3D the total is
// the nearest lattice (reported), and each region's mass is its ρ V / n_region (equal to m up
// to that rounding). Equal masses are what keeps the standard SPH momentum equation (9)
// well behaved across a density jump (Sod: 1 / 0.125); unequal masses on one lattice push
// the low-density side apart at the contact.
// The smoothing length is one for all particles (the paper's constant h):
//   h = h_factor · Δx_max   (default h_factor = 1.3),
// Δx_max the largest spacing L_a / n_a of any region (the lowest-density region's, up to the
// rounding of the counts), so that every region has at least the nominal number of neighbours
// (denser regions have more). Every region gets particles (plan_setup refuses one that would not).
//
// particles.smooth_interfaces = true replaces, at particles within 2h of another region, the
// step of the initial ρ and p by their Shepard-normalised SPH interpolants of the region values,
//   ρ_i = Σ_j m_j W_ij / Σ_j (m_j/ρ_j) W_ij,   p_i = Σ_j (m_j/ρ_j) p_j W_ij / Σ_j (m_j/ρ_j) W_ij,
// (velocity likewise; E_i from (10)). With the continuity equation (7) the density is never
// re-summed, so an unresolved density step stays inconsistent with the particle spacing: the
// first particle of the thin side has p/ρ² several times its neighbours' and is expelled
// (Sod at 1 : 0.125 reaches ρ < 0 within 10 steps). The interpolant is the step as the kernel
// resolves it. Particles without a neighbour in another region are untouched.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "sphark/hydro/system.hpp"
#include "sphark/scene.hpp"

namespace sphark {

struct InitialConditions {
  PhysicsParameters parameters;
  ParticleConstants constants;
  std::vector<double> state;  // StateLayout order (the gas; make_scene_system adds the boundaries')
  double spacing = 0.0;       // Δx_max (the largest region spacing; h = h_factor Δx_max)
};

// The derived quantities of a scene's set-up, checked before anything large is allocated and
// before the output is created (plan_setup). Every figure follows from the scene alone.
struct SetupPlan {
  std::size_t particles = 0;  // gas particles the set-up will place (the lattice total, N for a disk)
  // The most gas particles the run will hold: `particles`, or with an inflow boundary the domain
  // filled at boundary.inflow.density (its volume × that density / m), if more.
  double peak_particles = 0.0;
  double mass = 0.0;          // nominal particle mass m = M / N
  double spacing = 0.0;       // Δx_max (regions) or Δ(R) (disk)
  double spacing_min = 0.0;   // the smallest spacing (the densest region, the disk's centre)
  double h = 0.0;             // h_factor × spacing
  double neighbours = 0.0;    // particles within one kernel support at spacing_min (the most any has)
  double bytes_per_particle = 0.0;
  double bytes = 0.0;         // estimated memory of the run: peak_particles × bytes_per_particle
  double available = 0.0;     // MemAvailable of /proc/meminfo in bytes (0: unknown, not compared)
  // An upper estimate of the first CFL step (22)–(24): K min(h / (c_max (1 + 1.2 α)), sqrt(h/|g|)),
  // c_max the largest initial sound speed and g the uniform external acceleration (the actual
  // step can only be smaller: velocity divergence and pressure forces add to (23)–(24)); so
  // steps = t_end / first_step is a lower estimate of the steps the run takes.
  double sound_speed = 0.0;  // c_max
  double first_step = 0.0;
  double steps = 0.0;
  std::vector<std::array<long, 3>> counts;  // particles per axis of each region (empty for a disk)
};

// Checks every derived quantity of the set-up and throws CaseError, naming the keys, for one that
// cannot give a meaningful run: a region that gets no particle (with the counts), a width, mass,
// spacing or h that overflows, underflows or is not finite, a kernel support that reaches no
// neighbour or more than max_neighbours particles, more memory than MemAvailable, a first CFL step that is unbounded (all pressures 0,
// the gas at rest, no force) or 0, and more steps than integrator.max_steps. Cheap: no particle
// is placed. make_initial_conditions (and so make_disk) calls it first.
SetupPlan plan_setup(const Scene& scene);

// The most particles within one kernel support that plan_setup accepts: the pair loop costs
// ~10 ns a pair, so 1e5 neighbours is ~1 ms per particle and evaluation, beyond any run's budget
// (the cases have 5-150; a density contrast ρ_max/ρ_min multiplies the nominal count by it).
inline constexpr double max_neighbours = 1e5;

InitialConditions make_initial_conditions(const Scene& scene);

// A consistent start (issue 14): the paper scheme (sph.scheme = "paper": constant h, the density
// by the continuity equation (7), never re-summed) keeps a raw step between regions inconsistent
// with the particles: the kernel sums across the interface with the other region's spacing and
// p/ρ². Measured (tools/start_study.py, docs/cases.md "Set-up"), a raw step stops the run within
// its first steps once regions in contact differ beyond a few-fold in density or ~10^3 in
// pressure (Toro 1: the thin side's first particle reaches ρ < 0 at step 7; Toro 3 and 4: the
// cold side's first particle gets the hot side's p/ρ² in its energy equation (8), E < 0 at
// step 1), at every N and integrator, the sooner the larger h_factor. So a paper-scheme case
// whose regions in contact (a shared face, edge or corner, or across a periodic seam) differ by
// more than raw_step_density_ratio in density or raw_step_pressure_ratio in pressure is refused
// (CaseError naming the region's key and what to set: particles.smooth_interfaces = true or
// sph.scheme = "modern"), unless the case sets particles.smooth_interfaces itself: true resolves
// the step; an explicit false runs the raw step as asked, and the returned text is a warning
// for the log (empty otherwise). Fields given as expressions are not region steps and are not
// compared; [disk] and initial.file have no region steps. Which scheme parts are checked, as
// measured on toro_1, 3, 4: the density bound whenever h is constant (sph.conductivity alone
// still stops Toro 1 at step 7), the pressure bound only without conductivity too (alone, at
// α_u = 1, it runs Toro 3 and 4); an adaptive h (summation density; the modern scheme) runs
// all three and is never refused. Cheap: no particle is needed.
std::string check_consistent_start(const Scene& scene);

// The bounds of check_consistent_start: max/min of the two regions' value. Measured in 1D
// (N = 1000, 4000) and the 2D strip of shock_tube_2d, rk2 and CVODE, h_factor 1.0-4.0: the
// smallest failing density ratio is 1.2 (pressure 30-fold lower on the denser side, h_factor 3;
// 1.25 at the default 1.3 with 100-fold), the smallest failing pressure ratio 100 (equal
// densities, h_factor 3 and 4; 2000 at the default 1.3). Every point within both bounds ran, in
// either orientation; the cases' raw steps are 1.0011 (toro_5) and 10 (the paper's tube).
// Margins: 1.09 in density, 3.3 in pressure at the worst h_factor measured (4; 67 at 1.3).
inline constexpr double raw_step_density_ratio = 1.1;
inline constexpr double raw_step_pressure_ratio = 30.0;


// The SPH system of the scene with the particles of its boundaries (walls, inflow zone, outflow
// buffer; src/boundary/): ic.state and ic.constants are replaced by the system's (the gas, the
// boundary particles the state carries after it, the Morris walls' ρ and E in the wall block).
// A scene without walls or flow boundaries gets the plain gas system (it pays nothing for them).
// Throws std::invalid_argument for a geometry the search cannot take (a periodic axis shorter
// than 3 kernel supports).
std::unique_ptr<SphSystem> make_scene_system(const Scene& scene, InitialConditions& ic);

// The [disk] set-up (src/setup_disk.cpp; make_initial_conditions calls it for a case with a
// [disk]): a 2D gas disk ρ(r) = ρ0 / cosh(r/L) (28) out to r = R about disk.centre.
//
// Placement: equal-mass particles, m = M(R) / N with M(r) = 2π ∫ ρ r dr, on concentric rings
// (a centre particle, then rings). Ring edges are equally spaced in the coordinate
// k(r) = ∫ dr / Δ(r), Δ(r) = sqrt(m/ρ(r)) the local spacing, so every ring is about one local
// spacing wide; a ring holds (its annulus mass)/m particles (largest remainder: Σ = N exactly),
// which is ≈ 2πr/Δ: particles per ring ∝ circumference, azimuthal spacing ≈ radial spacing.
// Each ring sits at the mass midpoint of its annulus (edges moved to enclose exactly its mass,
// the outermost edge is R), and alternate rings are turned by half a spacing. Equal masses keep
// the SPH momentum equation (9) well behaved on a density that falls ~cosh(R/L)-fold; rings,
// unlike a lattice, fit the circular edge and carry the rotation without a lattice direction.
// Smoothing length (constant, the paper's scheme): h = h_factor · Δ(R), the spacing at the
// edge, so every particle has at least the nominal neighbour count; ic.spacing = Δ(R).
// State: ρ_i the SPH summation density of the placed particles (then, with constant h, (7)
// keeps ρ_i equal to the summation density); p_i from disk.eos (p = c_s² ρ or K ρ^γ), E_i (10).
// Velocities: circular, v_φ² = −r (⟨a_r⟩_SPH + ⟨a_r⟩_external), the ring-averaged radial
// accelerations of one Rhs evaluation at rest, i.e. r dΦ/dr + (r/ρ) dp/dr with the discrete
// pressure force the particles really feel; rings within 2h of the edge (whose kernel sees the
// vacuum) use the continuum (r/ρ) dp/dr of (28) instead. Counter-clockwise (L_z > 0).
InitialConditions make_disk(const Scene& scene);

// The [disk]'s part of plan_setup (setup_disk.cpp): particles, mass, spacing and c_max of the
// initial profile, checked (CaseError); plan_setup adds h, memory and the first step.
SetupPlan plan_disk(const Scene& scene);

// A number as the set-up's messages write it: %g with 4 digits (a limit reads 1e+308, not 309
// digits; 1e-320, stored as a subnormal 9.99989e-321, reads back as 1e-320).
std::string setup_message_number(double v);

// PhysicsParameters of a scene for a given smoothing length.
PhysicsParameters physics_parameters(const Scene& scene, double h);

}  // namespace sphark
