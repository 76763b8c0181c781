// A solver of its own that integrates a sphark scene with ITS OWN SUNDIALS integrator:
// ARKODE's ARKStep (not the ERKStep sphark uses inside) with an explicit-midpoint Butcher
// table, fixed steps chosen by sphark's CFL limit (22)–(24), on the public Rhs entry point
// sphark::rhs with a sphark::SphSystem* as user data. It writes snapshots at the case's output
// times in sphark's format, so that its output can be compared with `sphark run`.
//
//   consumer CASE OUTPUT.h5 [KEY=VALUE ...]
#include <cstdio>  // arkode_butcher.h uses FILE
#include <arkode/arkode_arkstep.h>
#include <arkode/arkode_butcher.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <algorithm>
#include <iostream>
#include <sphark/config.hpp>
#include <sphark/io/hdf5_output.hpp>
#include <sphark/rhs.hpp>
#include <sphark/run.hpp>
#include <sphark/setup.hpp>
#include <sphark/timestep.hpp>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: consumer CASE OUTPUT.h5 [KEY=VALUE ...]\n";
    return 2;
  }
  try {
    const std::vector<std::string> sets(argv + 3, argv + argc);
    const sphark::Scene scene = sphark::load_scene(argv[1], sets);
    sphark::InitialConditions ic = sphark::make_initial_conditions(scene);
    auto system = sphark::make_scene_system(scene, ic);  // the scene with its boundaries
    void* user_data = static_cast<sphark::OdeSystem*>(system.get());

    SUNContext ctx = nullptr;
    SUNContext_Create(nullptr, &ctx);
    const auto n = static_cast<sunindextype>(ic.state.size());
    N_Vector y = N_VNew_Serial(n, ctx), f = N_VNew_Serial(n, ctx);
    std::copy(ic.state.begin(), ic.state.end(), N_VGetArrayPointer(y));

    double t = 0.0;
    void* mem = ARKStepCreate(&sphark::rhs, nullptr, t, y, ctx);  // explicit part only
    const sunrealtype c[2] = {0.0, 0.5}, A[4] = {0.0, 0.0, 0.5, 0.0}, b[2] = {0.0, 1.0};
    ARKodeButcherTable midpoint = ARKodeButcherTable_Create(2, 2, 0, const_cast<sunrealtype*>(c),
                                                            const_cast<sunrealtype*>(A),
                                                            const_cast<sunrealtype*>(b), nullptr);
    if (!mem || ARKStepSetUserData(mem, user_data) != 0 || ARKStepSetTables(mem, 2, 0, nullptr, midpoint) != 0 ||
        ARKStepSetMaxNumSteps(mem, 100000000L) != 0) {
      std::cerr << "consumer: ARKStep set-up failed\n";
      return 1;
    }
    ARKodeButcherTable_Free(midpoint);

    sphark::io::SnapshotWriter out(argv[2], scene.dimension, scene.gamma, scene.case_text, true);
    const auto state = [&] { return std::span<const double>(N_VGetArrayPointer(y), ic.state.size()); };
    long steps = 0;
    if (scene.output.initial_snapshot) sphark::write_state_snapshot(out, *system, state(), t, 0);
    for (const double t_out : scene.output.times) {
      while (t < t_out) {
        // The CFL step of y^n needs the Rhs limits at (t, y^n): evaluate once (ARKStep
        // evaluates its first stage itself; the integrator is the consumer's business).
        if (sphark::rhs(t, y, f, user_data) != 0) {
          std::cerr << "consumer: non-physical state at t = " << t << "\n";
          return 1;
        }
        const double dt = sphark::step_towards(t, t_out, sphark::cfl_step(system->last_limits(), scene.integrator.courant_number));
        ARKStepSetFixedStep(mem, dt);
        double tret = t;
        const int flag = ARKStepEvolve(mem, t_out, y, &tret, ARK_ONE_STEP);
        if (flag < 0) {
          std::cerr << "consumer: ARKStepEvolve failed with flag " << flag << "\n";
          return 1;
        }
        t = tret;
        ++steps;
      }
      sphark::write_state_snapshot(out, *system, state(), t, steps);
    }
    out.close();
    long nfe = 0, nfi = 0;
    ARKStepGetNumRhsEvals(mem, &nfe, &nfi);
    std::cout << "consumer: " << system->particle_count() << " particles, " << steps << " ARKStep steps, " << nfe
              << " ARKStep Rhs calls, t = " << t << " -> " << argv[2] << "\n";
    ARKStepFree(&mem);
    N_VDestroy(y);
    N_VDestroy(f);
    SUNContext_Free(&ctx);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "consumer: " << e.what() << "\n";
    return 1;
  }
}
