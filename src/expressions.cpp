// Region fields as expressions, evaluated by muparser (expressions.hpp).
#include "sphark/expressions.hpp"

#include <muParser.h>

#include <cmath>
#include <string>

namespace sphark {
namespace {

// Which bound a field's values must satisfy (besides being finite).
enum class FieldBound { none, positive, non_negative };

// One compiled expression with its variables; evaluated at a position.
class Evaluator {
 public:
  Evaluator(const FieldExpression& e, const std::array<double, 3>& centre, int dimension, FieldBound bound)
      : e_(e), centre_(centre), dimension_(dimension), bound_(bound) {
    static constexpr const char* axes[3] = {"x", "y", "z"};
    try {
      // Only the coordinates of the case's dimension exist: "z" in a 2D case is an unknown variable.
      for (int d = 0; d < dimension; ++d) parser_.DefineVar(axes[d], &x_[d]);
      parser_.DefineVar("r", &r_);
      parser_.DefineVar("t", &t_);
      parser_.SetExpr(e.text);
    } catch (const mu::Parser::exception_type& err) {
      fail(err.GetMsg() + variables());
    }
  }

  // The value at `pos` (dimension components), checked: finite and within the bound. `particle`:
  // its index for messages (-1: a sample point of the mean).
  double operator()(const double* pos, long particle = -1) {
    double r2 = 0.0;
    for (int d = 0; d < dimension_; ++d) {
      x_[d] = pos[d];
      r2 += (pos[d] - centre_[d]) * (pos[d] - centre_[d]);
    }
    r_ = std::sqrt(r2);
    double v = 0.0;
    try {
      v = parser_.Eval();  // muparser reports syntax and unknown names at the first evaluation
    } catch (const mu::Parser::exception_type& err) {
      fail(err.GetMsg() + variables());
    }
    if (!std::isfinite(v)) fail(at(pos, particle) + " gives " + user_value_text(v) + "; must be finite");
    if (bound_ == FieldBound::positive && !(v > 0.0)) fail(at(pos, particle) + " gives " + user_value_text(v) + "; must be > 0");
    if (bound_ == FieldBound::non_negative && !(v >= 0.0))
      fail(at(pos, particle) + " gives " + user_value_text(v) + "; must be >= 0");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw CaseError(e_.where + " = \"" + e_.text + "\": " + what); }

  std::string variables() const {
    return dimension_ == 1 ? " (variables: x, r, t)" : dimension_ == 2 ? " (variables: x, y, r, t)" : " (variables: x, y, z, r, t)";
  }

  std::string at(const double* pos, long particle) const {
    std::string s = particle < 0 ? "at the sample point x = (" : "at particle " + std::to_string(particle) + ", x = (";
    for (int d = 0; d < dimension_; ++d) s += (d ? ", " : "") + user_value_text(pos[d]);
    return s + "), r = " + user_value_text(r_) + ",";
  }

  const FieldExpression& e_;
  std::array<double, 3> centre_;
  int dimension_;
  FieldBound bound_;
  double x_[3] = {0.0, 0.0, 0.0};
  double r_ = 0.0, t_ = 0.0;  // t: the set-up is at t = 0
  mu::Parser parser_;
};

double expression_mean(const FieldExpression& e, const Region& region, int dimension, FieldBound bound) {
  Evaluator f(e, region.expressions.centre, dimension, bound);
  static constexpr long per_axis[3] = {1024, 64, 16};
  const long n = per_axis[dimension - 1];
  long total = 1;
  for (int d = 0; d < dimension; ++d) total *= n;
  double sum = 0.0, first = 0.0;
  bool constant = true;
  for (long k = 0; k < total; ++k) {
    double pos[3];
    long rest = k;
    for (int d = 0; d < dimension; ++d, rest /= n)
      pos[d] = region.min[d] + (static_cast<double>(rest % n) + 0.5) * (region.max[d] - region.min[d]) / static_cast<double>(n);
    const double v = f(pos);
    if (k == 0) first = v;
    constant = constant && v == first;
    sum += v;
  }
  // A constant expression must give the same region as its number, bit for bit.
  return constant ? first : sum / static_cast<double>(total);
}

}  // namespace

void set_nominal_state(Region& region, int dimension) {
  const RegionExpressions& ex = region.expressions;
  if (ex.density) region.state.density = expression_mean(*ex.density, region, dimension, FieldBound::positive);
  if (ex.pressure) region.state.pressure = expression_mean(*ex.pressure, region, dimension, FieldBound::non_negative);
  for (int d = 0; d < dimension; ++d)
    if (ex.velocity[d]) region.state.velocity[d] = expression_mean(*ex.velocity[d], region, dimension, FieldBound::none);
}

void apply_region_expressions(const Scene& scene, const EquationOfState& eos, const std::vector<int>& region_of,
                              const std::vector<double>& pos, std::vector<double>& vel, std::vector<double>& rho,
                              std::vector<double>& ene, std::vector<double>& mass) {
  const int D = scene.dimension;
  for (std::size_t r = 0; r < scene.regions.size(); ++r) {
    const Region& reg = scene.regions[r];
    const RegionExpressions& ex = reg.expressions;
    if (!ex.any()) continue;
    std::optional<Evaluator> density, pressure;
    std::array<std::optional<Evaluator>, 3> velocity;
    if (ex.density) density.emplace(*ex.density, ex.centre, D, FieldBound::positive);
    if (ex.pressure) pressure.emplace(*ex.pressure, ex.centre, D, FieldBound::non_negative);
    for (int d = 0; d < D; ++d)
      if (ex.velocity[d]) velocity[d].emplace(*ex.velocity[d], ex.centre, D, FieldBound::none);
    for (std::size_t i = 0; i < region_of.size(); ++i) {
      if (region_of[i] != static_cast<int>(r)) continue;
      const double* x = &pos[i * D];
      const long id = static_cast<long>(i);
      for (int d = 0; d < D; ++d)
        if (velocity[d]) vel[i * D + d] = (*velocity[d])(x, id);
      if (!density && !pressure) continue;
      if (density) {
        rho[i] = (*density)(x, id);
        // ρ_i times the cell volume: m_region = ρ_mean V / n (expressions.hpp).
        mass[i] *= rho[i] / reg.state.density;
      }
      ene[i] = eos.energy(rho[i], pressure ? (*pressure)(x, id) : reg.state.pressure);  // (10)
    }
  }
}

}  // namespace sphark
