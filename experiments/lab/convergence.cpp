// convergence: the discretisation against the large-deflection cantilever
// (docs/model.md §15). One default strip clamped along +y under a dead tip
// load P along +x, alpha = P L^2 / EI = 1, 2, 5, 10, solved at n segments by
// dense Newton with the load ramped in ten steps (tests/test_cantilever.cpp).
//
// Two references, kept apart:
// - the published table (Bisshopp & Drucker, Mattiasson): 5 decimals, so it
//   is itself uncertain by 5e-6 (v/L, u/L, rad). Once the discretisation
//   error falls below ~1e-5 the error against it is the table's rounding,
//   and an order fitted there is meaningless; the fit against the table
//   uses only the n whose error is at least 20 times that rounding.
// - an extrapolated reference: Romberg's extrapolation of the three finest
//   n (n/4, n/2, n), which removes the 1/n^2 and 1/n^4 terms of the error.
//   It exists for every quantity and every alpha (the table gives the tip
//   angle only at alpha = 1 and 10).
// The measured order is the least-squares slope of log|error| against log n
// over the asymptotic range 20 <= n <= n_max / 2 (the finest n is part of the
// reference itself), and, independently of any reference, of log|v_n - v_2n|.
#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>

#include "experiments.hpp"
#include "parallel.hpp"
#include "ppcm/problems/cantilever.hpp"
#include "ppcm/solvers/dense_newton_system.hpp"
#include "ppcm/solvers/newton.hpp"

namespace ppcm::experiments {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Half a unit of the table's fifth decimal (v/L, u/L and rad alike).
constexpr double kTableRounding = 5e-6;

const std::array<const char*, 3> kQuantities = {"deflection", "shortening", "tip_angle"};

struct Solved {
  Eigen::Vector3d tip = Eigen::Vector3d::Constant(kNaN);  // v/L, u/L, rad
  bool converged = false;
  std::string message;
  int iterations = 0;
};

// As tests/test_cantilever.cpp: the load ramped in ten steps from straight
// (at alpha = 10 the straight start is far from the answer), |r| <= 1e-13.
Solved solve_cantilever(const StripProperties& strip, int n, double alpha) {
  Solved s;
  s.converged = true;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  NewtonOptions opt;
  opt.residual_tolerance = 1e-13;
  for (int k = 1; k <= 10; ++k) {
    CantileverProblem step(strip, n, alpha * k / 10.0);
    DenseNewtonSystem system(step, opt.singular_rcond);
    const SolveReport rep = newton_solve(system, opt, &x);
    s.iterations += rep.iterations;
    if (!rep.converged()) {
      s.converged = false;
      std::ostringstream os;
      os << "load step " << k << "/10: " << to_string(rep.status) << " (" << rep.message << ")";
      s.message = os.str();
      return s;
    }
  }
  CantileverProblem p(strip, n, alpha);
  s.tip = p.tip_response(x);
  return s;
}

// Least-squares slope of log|e| against log n, negated (the order); NaN
// with fewer than two usable points.
double fitted_order(const std::vector<int>& n, const std::vector<double>& e) {
  std::vector<double> X, Y;
  for (std::size_t i = 0; i < n.size(); ++i)
    if (std::isfinite(e[i]) && e[i] > 0) {
      X.push_back(std::log(double(n[i])));
      Y.push_back(std::log(e[i]));
    }
  if (X.size() < 2) return kNaN;
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < X.size(); ++i) mx += X[i], my += Y[i];
  mx /= X.size();
  my /= X.size();
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < X.size(); ++i) sxy += (X[i] - mx) * (Y[i] - my), sxx += (X[i] - mx) * (X[i] - mx);
  return -sxy / sxx;
}

std::string fmt(double v, int digits = 3) {
  std::ostringstream os;
  os << std::setprecision(digits) << v;
  return os.str();
}

}  // namespace

ExperimentOutcome run_convergence(const ExperimentConfig& config) {
  ExperimentOutcome out;
  const StripProperties strip = config.model.strips[0];
  const double L = strip.length;
  const std::vector<int> ns = config.quick ? std::vector<int>{5, 10, 20, 40, 80}
                                           : std::vector<int>{5, 10, 20, 40, 80, 160, 320, 640};
  const int n_max = ns.back();
  const auto& table = cantilever_table();
  const int na = int(table.size()), nn = int(ns.size());

  // Every (alpha, n), the largest n first (they take longest): parallel over jobs.
  std::vector<std::pair<int, int>> work;
  for (int j = nn - 1; j >= 0; --j)
    for (int a = 0; a < na; ++a) work.push_back({a, j});
  std::vector<Solved> solved(na * nn);
  config.progress->start("convergence: cantilever solves", long(work.size()));
  parallel_for(config.jobs, long(work.size()), [&](long k) {
    const auto [a, j] = work[k];
    solved[a * nn + j] = solve_cantilever(strip, ns[j], table[a].alpha);
    config.progress->tick();
  });
  config.progress->finish();
  for (int a = 0; a < na; ++a)
    for (int j = 0; j < nn; ++j)
      if (!solved[a * nn + j].converged) {
        out.ran = false;
        out.message = "the cantilever at alpha = " + fmt(table[a].alpha) + ", n = " + std::to_string(ns[j]) +
                      " did not converge: " + solved[a * nn + j].message;
        return out;
      }

  auto value = [&](int a, int j) { return solved[a * nn + j].tip; };
  // Romberg over n_max/4, n_max/2, n_max.
  std::vector<Eigen::Vector3d> reference(na);
  for (int a = 0; a < na; ++a) {
    const Eigen::Vector3d v1 = value(a, nn - 3), v2 = value(a, nn - 2), v3 = value(a, nn - 1);
    const Eigen::Vector3d r12 = (4.0 * v2 - v1) / 3.0, r23 = (4.0 * v3 - v2) / 3.0;
    reference[a] = (16.0 * r23 - r12) / 15.0;
  }
  auto tabulated = [&](int a, int i) -> double {
    const CantileverReference& r = table[a];
    return i == 0 ? r.deflection : i == 1 ? r.shortening : (r.tip_angle ? *r.tip_angle : kNaN);
  };
  // Dimensionless (v/L, u/L) to m; the angle stays in rad.
  auto to_si = [&](int i, double v) { return i < 2 ? v * L : v; };

  CsvTable errors("convergence",
                  {{"alpha", "1", "load parameter P L^2 / EI"},
                   {"load_N", "N", "the tip load P = alpha EI / L^2 (along +x, the strip along +y)"},
                   {"segments", "1", "n, segments of the strip"},
                   {"newton_iterations", "1", "Newton iterations over the ten load steps"},
                   {"deflection_m", "m", "tip deflection v (along the load)"},
                   {"shortening_m", "m", "tip shortening u (along the strip)"},
                   {"tip_angle_rad", "rad", "tip rotation"},
                   {"deflection_error_table_m", "m", "v - published v (table rounded to 5e-6 L)"},
                   {"shortening_error_table_m", "m", "u - published u (table rounded to 5e-6 L)"},
                   {"tip_angle_error_table_rad", "rad", "angle - published angle (empty: not tabulated)"},
                   {"deflection_error_ref_m", "m", "v - Romberg-extrapolated v (three finest n)"},
                   {"shortening_error_ref_m", "m", "u - Romberg-extrapolated u (three finest n)"},
                   {"tip_angle_error_ref_rad", "rad", "angle - Romberg-extrapolated angle (three finest n)"}});
  for (int a = 0; a < na; ++a)
    for (int j = 0; j < nn; ++j) {
      const Eigen::Vector3d v = value(a, j);
      std::vector<CsvCell> row{table[a].alpha, table[a].alpha * strip.bending_stiffness() / (L * L),
                               static_cast<long long>(ns[j]), static_cast<long long>(solved[a * nn + j].iterations)};
      for (int i = 0; i < 3; ++i) row.push_back(to_si(i, v(i)));
      for (int i = 0; i < 3; ++i) row.push_back(to_si(i, v(i) - tabulated(a, i)));
      for (int i = 0; i < 3; ++i) row.push_back(to_si(i, v(i) - reference[a](i)));
      errors.add(row);
    }

  // Orders per (alpha, quantity).
  CsvTable orders("convergence_orders",
                  {{"alpha", "1", "load parameter P L^2 / EI"},
                   {"quantity", "", "deflection, shortening or tip_angle"},
                   {"unit", "", "of the values and errors of this row (m or rad)"},
                   {"published", "m or rad", "the table's value (empty: not tabulated)"},
                   {"reference", "m or rad", "the Romberg-extrapolated value"},
                   {"reference_minus_published", "m or rad", "how far the extrapolation is from the table"},
                   {"error_n20_table", "m or rad", "error at n = 20 (the default model) against the table"},
                   {"error_n20_ref", "m or rad", "error at n = 20 against the extrapolated reference"},
                   {"order_ref", "1", "-slope of log|error vs reference|, 20 <= n <= n_max/2"},
                   {"order_successive", "1", "-slope of log|v_n - v_2n|, n >= 20 (no reference needed)"},
                   {"order_table", "1", "-slope of log|error vs table| where it is >= 20x the table's rounding"},
                   {"table_fit_points", "1", "how many n that fit against the table had"}});
  std::vector<int> fit_n;
  for (int n : ns)
    if (n >= 20 && n <= n_max / 2) fit_n.push_back(n);
  const int j20 = int(std::find(ns.begin(), ns.end(), 20) - ns.begin());
  double order_min = INFINITY, order_max = -INFINITY, ref_table_max = 0, succ_min = INFINITY, succ_max = -INFINITY;
  double err20_max = 0;  // |error vs table| at n = 20, dimensionless (of L, or rad)
  nlohmann::ordered_json per_alpha = nlohmann::ordered_json::array();
  for (int a = 0; a < na; ++a) {
    nlohmann::ordered_json ja;
    ja["alpha"] = table[a].alpha;
    for (int i = 0; i < 3; ++i) {
      std::vector<double> e_ref, e_succ, e_tab;
      std::vector<int> n_succ, n_tab;
      for (int n : fit_n) {
        const int j = int(std::find(ns.begin(), ns.end(), n) - ns.begin());
        e_ref.push_back(std::abs(value(a, j)(i) - reference[a](i)));
      }
      for (int j = 0; j + 1 < nn; ++j)
        if (ns[j] >= 20) {
          n_succ.push_back(ns[j]);
          e_succ.push_back(std::abs(value(a, j)(i) - value(a, j + 1)(i)));
        }
      const double pub = tabulated(a, i);
      for (int j = 0; j < nn; ++j)
        if (std::isfinite(pub) && std::abs(value(a, j)(i) - pub) >= 20 * kTableRounding) {
          n_tab.push_back(ns[j]);
          e_tab.push_back(std::abs(value(a, j)(i) - pub));
        }
      const double p_ref = fitted_order(fit_n, e_ref), p_succ = fitted_order(n_succ, e_succ),
                   p_tab = fitted_order(n_tab, e_tab);
      order_min = std::min(order_min, p_ref);
      order_max = std::max(order_max, p_ref);
      succ_min = std::min(succ_min, p_succ);
      succ_max = std::max(succ_max, p_succ);
      if (std::isfinite(pub)) {
        ref_table_max = std::max(ref_table_max, std::abs(reference[a](i) - pub));
        err20_max = std::max(err20_max, std::abs(value(a, j20)(i) - pub));
      }
      orders.add({table[a].alpha, std::string(kQuantities[i]), std::string(i < 2 ? "m" : "rad"), to_si(i, pub),
                  to_si(i, reference[a](i)), to_si(i, reference[a](i) - pub), to_si(i, value(a, j20)(i) - pub),
                  to_si(i, value(a, j20)(i) - reference[a](i)), p_ref, p_succ, p_tab,
                  static_cast<long long>(n_tab.size())});
      nlohmann::ordered_json q;
      q["order_vs_reference"] = p_ref;
      q["order_successive_differences"] = p_succ;
      q["order_vs_table"] = std::isfinite(p_tab) ? nlohmann::ordered_json(p_tab) : nlohmann::ordered_json();
      q["reference"] = to_si(i, reference[a](i));
      q["published"] = std::isfinite(pub) ? nlohmann::ordered_json(to_si(i, pub)) : nlohmann::ordered_json();
      q["error_n20_vs_table"] =
          std::isfinite(pub) ? nlohmann::ordered_json(to_si(i, value(a, j20)(i) - pub)) : nlohmann::ordered_json();
      q["error_n20_vs_reference"] = to_si(i, value(a, j20)(i) - reference[a](i));
      ja[kQuantities[i]] = q;
    }
    per_alpha.push_back(ja);
  }
  out.tables = {errors, orders};

  out.summary["strip_length_m"] = L;
  out.summary["segments_list"] = ns;
  out.summary["fit_range"] = {fit_n.front(), fit_n.back()};
  out.summary["reference"] = "Romberg extrapolation of n = " + std::to_string(ns[nn - 3]) + ", " +
                             std::to_string(ns[nn - 2]) + ", " + std::to_string(ns[nn - 1]);
  out.summary["table_rounding"] = kTableRounding;
  out.summary["order_vs_reference_min"] = order_min;
  out.summary["order_vs_reference_max"] = order_max;
  out.summary["order_successive_min"] = succ_min;
  out.summary["order_successive_max"] = succ_max;
  out.summary["reference_minus_table_max"] = ref_table_max;
  out.summary["error_n20_vs_table_max"] = err20_max;
  out.summary["per_alpha"] = per_alpha;

  std::ostringstream range;
  range << "n = " << fit_n.front() << ".." << fit_n.back();
  out.claims.push_back({"the discretisation converges with order 2 (docs/model.md §3: error O(1/n^2)): the fitted "
                        "order of every tip quantity at every alpha is 2 +- 0.1",
                        order_min >= 1.9 && order_max <= 2.1 && succ_min >= 1.9 && succ_max <= 2.1,
                        "against the extrapolated reference over " + range.str() + ": " + fmt(order_min, 4) +
                            " .. " + fmt(order_max, 4) + "; from successive differences (no reference): " +
                            fmt(succ_min, 4) + " .. " + fmt(succ_max, 4)});
  out.claims.push_back({"the extrapolated discretisation reproduces the published table to its last digit (|ref - "
                        "table| <= 1e-5, one unit of its 5th decimal, in L or rad)",
                        ref_table_max <= 1e-5,
                        "largest |ref - table| = " + fmt(ref_table_max, 3) + " (dimensionless), the table's rounding " +
                            fmt(kTableRounding, 2)});
  out.claims.push_back({"at the default n = 20 the tip quantities are within 1e-3 (of L, or rad) of the table",
                        err20_max <= 1e-3, "largest |error| at n = 20: " + fmt(err20_max, 3) + " = " +
                                               fmt(err20_max * L * 1e3, 3) + " mm for a deflection"});

  std::ostringstream head;
  head << std::left << std::setw(7) << "alpha" << std::setw(12) << "quantity" << std::right << std::setw(13)
       << "err n=20" << std::setw(13) << "err n=" + std::to_string(n_max) << std::setw(13) << "ref-table"
       << std::setw(10) << "order" << std::setw(10) << "succ.";
  out.table_lines.push_back(head.str());
  for (int a = 0; a < na; ++a)
    for (int i = 0; i < 3; ++i) {
      const double pub = tabulated(a, i);
      std::ostringstream os;
      os << std::left << std::setw(7) << table[a].alpha << std::setw(12) << kQuantities[i] << std::right
         << std::setprecision(3) << std::setw(13) << (std::isfinite(pub) ? value(a, j20)(i) - pub : kNaN)
         << std::setw(13) << (std::isfinite(pub) ? value(a, nn - 1)(i) - pub : kNaN) << std::setw(13)
         << reference[a](i) - pub << std::setw(10) << std::setprecision(4)
         << per_alpha[a][kQuantities[i]]["order_vs_reference"].get<double>() << std::setw(10)
         << per_alpha[a][kQuantities[i]]["order_successive_differences"].get<double>();
      out.table_lines.push_back(os.str());
    }
  out.table_lines.push_back("errors in L (v/L, u/L) or rad against the published table (nan: not tabulated); order: "
                            "against the extrapolated reference, succ.: from successive differences");
  out.figures = {"convergence.png"};
  out.ran = true;
  return out;
}

}  // namespace ppcm::experiments
