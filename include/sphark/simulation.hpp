// The simulation loop (DESIGN.md "simulation.hpp"): set-up, stepping, the between-step
// boundary actions and observers, shared by `sphark run`, `sphark bench accuracy`,
// `sphark bench stability` and the C API — one loop, the full scene everywhere, one failure
// message.
//
//   Simulation sim(scene);                      // initial conditions, system, integrator
//   sim.add_observer(my_observer);              // after every step, at every output time
//   const auto failure = sim.run();             // every output time of the scene
//
// A step is: the max_steps check, one integrator step (never past the target time), then the
// boundaries' actions (inflow, outflow, re-entry: a new particle set re-initialises the
// integrator), then the observers.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sphark/hydro/system.hpp"
#include "sphark/integrate/integrator.hpp"
#include "sphark/integrate/vectors.hpp"
#include "sphark/scene.hpp"
#include "sphark/setup.hpp"

namespace sphark {

class Simulation;

// Sees the run as it goes; the default of each hook does nothing.
class Observer {
 public:
  virtual ~Observer() = default;
  // At the start (after set-up, before the first step).
  virtual void at_start(const Simulation&) {}
  // After every accepted step and the boundary actions that followed it.
  virtual void after_step(const Simulation&) {}
  // When the run reaches scene.output.times[k].
  virtual void at_output(const Simulation&, std::size_t /*k*/) {}
};

// Where a run starts when it is not t = 0 with the set-up's state (a restart).
struct StartPoint {
  std::vector<double> state;  // the system's state layout (that of `particles` when given)
  // A scene with boundaries: the particle set `state` belongs to (load_restart), in place of
  // the set-up's; the gas of a scene without boundaries is the set-up's particles.
  std::optional<ParticleSet> particles;
  double time = 0.0;
  long step = 0, rhs_evaluations = 0;
  std::size_t snapshot = 0;  // a restart: the index of its snapshot in the file it came from
};

// Conserved totals of the gas: Σ m, Σ m u, Σ m (½|u|² + E).
struct Totals {
  double mass = 0.0;
  std::array<double, 3> momentum{0.0, 0.0, 0.0};
  double energy = 0.0;
};
Totals totals(const SphSystem& system, std::span<const double> y);

// The gas particles of a state, as a state of their own (no boundary particles, no wall block).
std::vector<double> gas_state(const SphSystem& system, std::span<const double> y);

// The one text of a failed run: "integration stopped at t = …, step …: … (particle id …: …)".
std::string describe_failure(const IntegrationError& e, long step_offset);

class Simulation {
 public:
  // The scene's set-up (CaseError for a scene that cannot be set up, or whose raw region step the
  // scheme cannot start from: setup.hpp, check_consistent_start), on `threads` Rhs threads
  // (0: OpenMP's default); from `start` instead of t = 0 when given; the state an MPI vector over
  // `comm` when that is an MPI communicator (integrate/vectors.hpp). On more than one rank the
  // particles are decomposed (SphSystem::distribute, from the whole set-up's or `start`'s state
  // given to every rank; so far free, periodic and Monaghan wall sides and the paper's scheme:
  // CaseError otherwise), state() is this rank's particles, and every member function is
  // collective: every rank calls it.
  explicit Simulation(const Scene& scene, int threads = 0, std::optional<StartPoint> start = std::nullopt,
                      parallel::Communicator comm = {});
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  const Scene& scene() const { return scene_; }
  // The set-up's parameters and spacing; its state and constants are released once the
  // simulation is made (the integrator holds the state: state(), system().particles()).
  const InitialConditions& initial_conditions() const { return ic_; }
  // The warning of check_consistent_start for a raw step run as the case asks (empty: none).
  const std::string& start_warning() const { return start_warning_; }
  SphSystem& system() { return *system_; }
  const SphSystem& system() const { return *system_; }
  const Integrator& integrator() const { return *integrator_; }
  double time() const { return integrator_->time(); }
  double start_time() const { return start_time_; }
  // Steps and Rhs evaluations since t = 0 (a restart counts those before it).
  long step() const { return start_step_ + integrator_->counters().steps; }
  long rhs_evaluations() const { return start_evaluations_ + integrator_->counters().rhs_evaluations; }
  std::span<const double> state() const { return integrator_->state(); }
  // Wall time of the state vectors' operations since the set-up (`sphark run -v`).
  const VectorTimes& vector_times() const { return vectors_->times(); }

  // The conserved totals of the gas of every rank (Σ over ranks in rank order); its count.
  Totals totals() const;
  std::size_t gas_count() const;
  // The ranks the particles are spread over (decomposed when it has more than one).
  const parallel::Communicator& communicator() const;

  // Replaces the state and time (the integrator restarts from them).
  void set_state(std::span<const double> y, double t);

  void add_observer(Observer& o) { observers_.push_back(&o); }

  // One step towards t_stop (never past it). Throws IntegrationError.
  void step(double t_stop);
  // Steps until time() == t. Throws IntegrationError.
  void advance_to(double t);
  // Every output time after the start, notifying the observers; the failure text if the
  // integration stopped (the state is then the last accepted one), else nothing.
  std::optional<std::string> run();

 private:
  Scene scene_;
  InitialConditions ic_;
  std::string start_warning_;
  std::unique_ptr<SphSystem> system_;
  std::shared_ptr<StateVectors> vectors_;
  std::unique_ptr<Integrator> integrator_;
  std::vector<Observer*> observers_;
  double start_time_ = 0.0;
  long start_step_ = 0, start_evaluations_ = 0;
};

}  // namespace sphark
