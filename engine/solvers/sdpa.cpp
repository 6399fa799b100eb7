#include "engine/solvers/sdpa.hpp"
#include "engine/timer.hpp"

// SDPA 7.3's callable library. Its headers declare `using namespace std` and use unqualified names,
// so they are included here only, after every other header.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include <sdpa_call.h>

// The projection problem as SDPA's primal (the problem with the free variables):
//
//   minimise c^T y   subject to   X = sum_k F_k y_k - F_0 >= 0   (block diagonal, y free)
//
// Variables, for every "active" point (free, and named by some constraint with a nonzero
// coefficient): its displacement from the target in units of a length scale ell,
// x_i = x*_i + ell u_i, and one epigraph variable t_i. Free points no constraint touches stay at
// their targets; fixed points are constants folded into F_0. Blocks:
//   - per active point (4x4):  [[t_i, a_i^T], [a_i, I_3]] >= 0, a_i = sqrt(kappa m_i / mbar) u_i,
//     i.e. t_i >= kappa (m_i / mbar) |u_i|^2;
//   - per element with `upper` (6x6):  [[s_max I, F], [F^T, s_max I]] >= 0;
//   - per element with `lower` (3x3):  (R^T F + F^T R) / 2 - s_min I >= 0, R = e.frame;
//   - one LP (diagonal) block for the linear rows: one entry per finite side, value - lo >= 0 and
//     hi - value >= 0, each divided by a positive scale;
//   - per metric block b (ProjectionProblem::metric; its free points are all active, and it has
//     its own epigraph variable t_b): [[t_b, c^T], [c, I_r]] >= 0, c = sqrt(kappa / mbar) L^T u_b
//     with K_b = L L^T of rank r, i.e. t_b >= kappa (u_b^T K_b u_b) / mbar.
// Cost: sqrt(w) on every t_i and t_b, 0 on every u, kappa = sqrt(w): SDPA's objective is
// w * objective / (mbar ell^2). See choose_cost_weight and solve() for w.
//
// Per-iteration data: the library has no callback; its display stream (setDisplay) prints one
// line per iteration (mu, residuals, objectives) that could be parsed from a memory stream, but
// without positions, so a trace from it would lack violation and objective. The trace holds the
// final point only. (Solving again with maxIteration = k for every k would be quadratic.)

namespace taut {
namespace {

// One block of the F_k: entries F_k(i, j) (0-based, any triangle on input), k = 0 is F_0.
struct Block {
  struct Entry {
    int k, i, j;
    double v;
  };
  int size = 0;
  bool lp = false;
  std::vector<Entry> entries;

  // The block's value at y = 0 (SDPA takes F_0 = -constant).
  void constant(int i, int j, double v) { add(0, i, j, -v); }
  // Coefficient of variable k (1-based) at (i, j).
  void coef(int k, int i, int j, double v) { add(k, i, j, v); }
  void add(int k, int i, int j, double v) {
    if (i > j) std::swap(i, j);
    entries.push_back({k, i, j, v});
  }
  // Sums duplicates (a point named twice by one element) and drops zeros: SDPA wants each
  // upper-triangle entry once.
  void finish() {
    std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
      return a.k != b.k ? a.k < b.k : a.i != b.i ? a.i < b.i : a.j < b.j;
    });
    std::vector<Entry> merged;
    for (const Entry& e : entries) {
      if (!merged.empty() && merged.back().k == e.k && merged.back().i == e.i && merged.back().j == e.j)
        merged.back().v += e.v;
      else
        merged.push_back(e);
    }
    merged.erase(std::remove_if(merged.begin(), merged.end(), [](const Entry& e) { return e.v == 0.0; }), merged.end());
    entries = std::move(merged);
  }
};

// How far an element's LMIs are from holding at F (0 when they hold): upper sigma_max(F) - s_max,
// lower s_min - lambda_min(sym(R^T F)). This is the LMI's own measure, not check_element's
// (which, for the lower side, uses sigma_min, not the frame's convex subset).
double lmi_violation(const ProjElement& e, const Mat3& F) {
  double v = 0;
  if (e.upper) {
    Eigen::JacobiSVD<Mat3> svd(F);
    v = std::max(v, svd.singularValues()[0] - e.s_max);
  }
  if (e.lower) {
    const Mat3 S = 0.5 * (e.frame.transpose() * F + F.transpose() * e.frame);
    Eigen::SelfAdjointEigenSolver<Mat3> eig(S, Eigen::EigenvaluesOnly);
    v = std::max(v, e.s_min - eig.eigenvalues()[0]);
  }
  return v;
}

double row_violation(const LinearRow& r, double value) { return std::max({0.0, r.lo - value, value - r.hi}); }

const char* phase_name(SDPA::PhaseType ph) {
  switch (ph) {
    case SDPA::noINFO:
      return "noINFO";
    case SDPA::pFEAS:
      return "pFEAS";
    case SDPA::dFEAS:
      return "dFEAS";
    case SDPA::pdFEAS:
      return "pdFEAS";
    case SDPA::pdINF:
      return "pdINF";
    case SDPA::pFEAS_dINF:
      return "pFEAS_dINF";
    case SDPA::pINF_dFEAS:
      return "pINF_dFEAS";
    case SDPA::pdOPT:
      return "pdOPT";
    case SDPA::pUNBD:
      return "pUNBD";
    case SDPA::dUNBD:
      return "dUNBD";
  }
  return "unknown";
}

// Objective weight w, from an estimate E of the objective in scaled units (objective / (mbar ell^2)).
// SDPA's stopping test is relative only while |objective| >= 1; below that it is absolute
// (gap < epsilonStar), and on unit-sized sheets, whose objective is far below 1, it stalls at
// pdFEAS instead of reaching pdOPT (TOOLCHAIN.md). So the objective is scaled to put E near 100
// in SDPA's units (10 gave pdFEAS on half the cases tried, 100 and 1000 pdOPT on all of them).
//
// E (see solve()) sums per-element and per-row least motions. Neighbouring elements share points,
// so E can overstate a local correction by about the number of elements around a point (SDPA's
// objective then ~10 at worst); a uniform stretch of a sheet accumulates motion across the mesh,
// so E can understate it by orders of magnitude (objective 1e3 to 1e4 on the sheets tried:
// harmless, the test is then relative; the bound on the dual objective is raised to match, see
// solve()). Clamped to [1e-6, 1e6] so that neither the cost nor the dual solution becomes
// extreme (a cap of 1e8 made sheets within 1e-7 of their limits stall at pdFEAS, 1e10 made a glue
// row fail at noINFO); w = 1 when nothing is violated at the targets (the optimum is then the
// targets, objective 0, and no scaling helps).
double choose_cost_weight(double estimate) {
  if (!(estimate > 0.0)) return 1.0;
  return std::clamp(100.0 / estimate, 1e-6, 1e6);
}

// SDPA writes some diagnostics to std::cout whatever its display setting ("Strange behavior :
// primal < dual :: line 158 in sdpa_solve.cpp", "pFEAS_dINF criteria ..."): they are captured for
// the report's message and kept off our stdout.
class CoutCapture {
 public:
  CoutCapture() : old_(std::cout.rdbuf(buf_.rdbuf())) {}
  ~CoutCapture() { std::cout.rdbuf(old_); }
  CoutCapture(const CoutCapture&) = delete;
  CoutCapture& operator=(const CoutCapture&) = delete;
  // One line per distinct message, without SDPA's " :: line N in file" suffix, joined by "; ".
  std::string messages() const {
    std::istringstream in(buf_.str());
    std::vector<std::string> seen;
    std::string line, out;
    while (std::getline(in, line)) {
      const auto at = line.find(" :: line ");
      if (at != std::string::npos) line.erase(at);
      while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.pop_back();
      if (line.empty() || std::find(seen.begin(), seen.end(), line) != seen.end()) continue;
      seen.push_back(line);
      out += (out.empty() ? "" : "; ") + line;
    }
    return out;
  }

 private:
  std::ostringstream buf_;
  std::streambuf* old_;
};

// SDPA keeps process-wide state (its std::cout messages, which CoutCapture redirects, and its
// internal statics), so one solve runs at a time.
std::mutex sdpa_mutex;

}  // namespace

// The problem written in SDPA's block form, solved, and read back: the block numbering is shared by
// the writing and the reading, so they stay one function.
SolveReport SdpaSolver::solve(const ProjectionProblem& p, Points& x, bool /*warm*/) {
  // `warm` is ignored: SDPA's own infeasible start (X = Y = lambdaStar I, y = 0) is what it is
  // tuned for; an initial point would need X and Y as well (setInitPoint / inputInit*).
  const auto t0 = Clock::now();
  validate(p);
  const int n = p.num_points();

  SolveReport rep;
  rep.solver = "sdpa";
  x = p.target;  // what every failure leaves
  solved_ = nullptr;
  lower_z_.clear();
  std::vector<int> lower_block(p.elements.size(), -1);  // the element's lower LMI block (0-based)
  auto finish = [&](SolveStatus status, std::string message) {
    rep.status = status;
    rep.message = std::move(message);
    rep.wall_s = seconds_since(t0);
    record_result(rep, p, x);
    if (rep.trace.empty()) {
      TracePoint tp{};
      tp.wall_s = rep.wall_s;
      tp.max_violation = rep.max_violation;
      tp.flipped = rep.flipped;
      tp.objective = rep.objective;
      rep.trace.push_back(tp);
    }
    return rep;
  };

  // SDPA's accuracy: epsilonStar (relative gap) and epsilonDash (feasibility) from the settings,
  // clamped to [1e-8, 1e-2]. In double precision SDPA reaches relative gaps of 1e-9 to 7e-9 on
  // these problems and then stops by its own test ("Strange behavior : primal < dual") at pdFEAS;
  // asked for the default 1e-9, it ended pdFEAS on rows and on noisy sheets with answers as good
  // as the pdOPT ones (objective within 1e-9). The objective's actual error was about a tenth of
  // the reported relative gap in every case with a known answer.
  const double eps = std::clamp(settings_.tolerance, 1e-8, 1e-2);

  // 1. Constraints that involve free points. Those with fixed points only are constants: dropped
  //    when they hold (to within eps), reported as infeasible when they do not.
  auto free_in = [&](const ProjElement& e, int a) { return !p.fixed[e.v[a]] && e.G.row(a).squaredNorm() > 0.0; };
  std::vector<int> elems, rows;
  std::string constant_failures;
  for (int k = 0; k < int(p.elements.size()); ++k) {
    const ProjElement& e = p.elements[k];
    if (!e.upper && !e.lower) continue;
    bool any = false;
    for (int a = 0; a < 4; ++a) any = any || free_in(e, a);
    if (any) {
      elems.push_back(k);
    } else if (lmi_violation(e, element_F(e, p.target)) > eps) {
      rep.offending.push_back(k);
    }
  }
  for (int k = 0; k < int(p.rows.size()); ++k) {
    const LinearRow& r = p.rows[k];
    if (!std::isfinite(r.lo) && !std::isfinite(r.hi)) continue;
    bool any = false;
    for (const auto& t : r.terms) any = any || (!p.fixed[t.point] && t.coef.squaredNorm() > 0.0);
    if (any) {
      rows.push_back(k);
    } else if (row_violation(r, row_value(r, p.target)) > eps * std::max({1.0, std::abs(r.lo), std::abs(r.hi)})) {
      constant_failures += (constant_failures.empty() ? "" : ", ") + std::string("row ") + std::to_string(k) +
                           (r.label.empty() ? "" : " (" + r.label + ")");
    }
  }
  if (!rep.offending.empty() || !constant_failures.empty()) {
    std::string msg = "constraints on fixed points only are violated:";
    if (!rep.offending.empty()) msg += " " + std::to_string(rep.offending.size()) + " element(s)";
    if (!constant_failures.empty()) msg += " " + constant_failures;
    return finish(SolveStatus::Infeasible, msg);
  }

  // 2. Active points and SDPA's variable numbers (1-based): u of active point a, coordinate c, is
  //    3a + c + 1; t_a is 3 nA + a + 1.
  std::vector<int> var(n, -1), active;
  auto activate = [&](int i) {
    if (var[i] < 0) {
      var[i] = int(active.size());
      active.push_back(i);
    }
  };
  for (int k : elems)
    for (int a = 0; a < 4; ++a)
      if (free_in(p.elements[k], a)) activate(p.elements[k].v[a]);
  for (int k : rows)
    for (const auto& t : p.rows[k].terms)
      if (!p.fixed[t.point] && t.coef.squaredNorm() > 0.0) activate(t.point);
  // A metric block couples its points: once one moves, the others move with it, so every free
  // point of a metric block is a variable when any constraint is (no constraint: x* is optimal).
  if (!active.empty())
    for (const MetricBlock& b : p.metric)
      for (const int v : b.v)
        if (v >= 0 && !p.fixed[v]) activate(v);
  const int nA = int(active.size());
  if (nA == 0) return finish(SolveStatus::Optimal, "no constraint involves a free point");
  auto uvar = [&](int point, int c) { return 3 * var[point] + c + 1; };
  auto tvar = [&](int a) { return 3 * nA + a + 1; };
  // metric block b's epigraph variable, t_b >= (sqrt(w) / mbar) |L_b^T u_b|^2 with K_b = L_b L_b^T
  auto mvar = [&](int b) { return 4 * nA + b + 1; };

  // 3. Scales. mbar: the mean mass of the active points. ell (length): with elements, the
  //    geometric mean of 1 / |G|_F (about an element's size), so that the F coefficients ell G are
  //    of order 1; with rows only, the rms motion per point that the rows' estimate asks for
  //    (below), so that u is of order 1 (1 when no row is violated).
  double mbar = 0;
  for (int i : active) mbar += p.mass[i];
  mbar /= nA;
  // The objective estimate in physical units (kg m^2): for every element the least mass-weighted
  // motion of its own free points that changes F by its LMI violation v, v^2 / sum_a |g_a|^2 / m_a;
  // for every row the least motion that meets it alone, r^2 / sum_k |c_k|^2 / m_k.
  double est_elems = 0, est_rows = 0;
  for (int k : elems) {
    const ProjElement& e = p.elements[k];
    const double v = lmi_violation(e, element_F(e, p.target));
    if (v <= 0) continue;
    double denom = 0;
    for (int a = 0; a < 4; ++a)
      if (free_in(e, a)) denom += e.G.row(a).squaredNorm() / p.mass[e.v[a]];
    est_elems += v * v / denom;
  }
  for (int k : rows) {
    const LinearRow& r = p.rows[k];
    const double v = row_violation(r, row_value(r, p.target));
    if (v <= 0) continue;
    double denom = 0;
    for (const auto& t : r.terms)
      if (!p.fixed[t.point]) denom += t.coef.squaredNorm() / p.mass[t.point];
    est_rows += v * v / denom;
  }
  double ell = 1.0;
  if (!elems.empty()) {
    double log_sum = 0;
    for (int k : elems) log_sum -= std::log(p.elements[k].G.norm());
    ell = std::exp(log_sum / double(elems.size()));
  } else if (est_rows > 0) {
    ell = std::sqrt(est_rows / (mbar * nA));
  }
  const double estimate = (est_elems + est_rows) / (mbar * ell * ell);  // in SDPA's units, before w
  const double w = choose_cost_weight(estimate);
  // w is shared between the cost and the epigraph blocks: cost sqrt(w) on t_i and
  // t_i >= sqrt(w) (m_i / mbar) |u_i|^2, so SDPA's objective is w * objective / (mbar ell^2) either
  // way. Putting all of w into the cost makes the dual blocks of the t_i (whose corner is the cost)
  // large against SDPA's initial point lambdaStar I = 100 I: with w ~ 3000 on a two-point glue row
  // it stopped after 4 iterations (dFEAS) or called the row infeasible (pdINF); half and half
  // reached pdOPT on every feasible case tried (tetrahedra, glue rows, sheets of 32 to 512
  // triangles stretched, compressed, jittered, within 1e-7 of their limits, with rows).
  const double kappa = std::sqrt(w);

  // 4. Blocks.
  std::vector<Block> blocks;
  blocks.reserve(nA + 2 * elems.size() + p.metric.size() + 1);
  int nB = 0;  // metric blocks with a free point
  for (const MetricBlock& mb : p.metric) {
    // K restricted to the block's free points, factored as L L^T through its eigenvectors
    std::vector<int> pts;
    for (int a = 0; a < 4; ++a)
      if (mb.v[a] >= 0 && !p.fixed[mb.v[a]]) pts.push_back(a);
    if (pts.empty()) continue;
    const int q = 3 * int(pts.size());
    Eigen::MatrixXd Kf(q, q);
    for (int i = 0; i < int(pts.size()); ++i)
      for (int j = 0; j < int(pts.size()); ++j) Kf.block<3, 3>(3 * i, 3 * j) = mb.K.block<3, 3>(3 * pts[i], 3 * pts[j]);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Kf);
    const double top = eig.eigenvalues().cwiseAbs().maxCoeff();
    Block b;
    b.size = 1;
    b.coef(mvar(nB), 0, 0, 1.0);
    for (int r = 0; r < q; ++r) {
      const double lam = eig.eigenvalues()[r];
      if (!(lam > 1e-13 * top)) continue;  // PSD by contract: what is below is rounding
      const int row = b.size++;
      const double sl = std::sqrt(kappa * lam / mbar);
      b.constant(row, row, 1.0);
      for (int i = 0; i < int(pts.size()); ++i)
        for (int c = 0; c < 3; ++c) {
          const double v = sl * eig.eigenvectors()(3 * i + c, r);
          if (v != 0.0) b.coef(uvar(mb.v[pts[i]], c), 0, row, v);
        }
    }
    if (b.size == 1) continue;  // a zero block
    b.finish();
    blocks.push_back(std::move(b));
    ++nB;
  }
  for (int a = 0; a < nA; ++a) {
    const int i = active[a];
    Block b;
    b.size = 4;
    b.coef(tvar(a), 0, 0, 1.0);
    const double sm = std::sqrt(kappa * p.mass[i] / mbar);
    for (int c = 0; c < 3; ++c) {
      b.coef(uvar(i, c), 0, 1 + c, sm);
      b.constant(1 + c, 1 + c, 1.0);
    }
    b.finish();
    blocks.push_back(std::move(b));
  }
  for (int k : elems) {
    const ProjElement& e = p.elements[k];
    const Mat3 F0 = element_F(e, p.target);
    // F(i, j) = sum_a x_{v[a]}(i) G(a, j): u_{v[a], c} enters row c of F with ell G(a, j).
    if (e.upper) {
      Block b;
      b.size = 6;
      for (int i = 0; i < 3; ++i) {
        b.constant(i, i, e.s_max);
        b.constant(3 + i, 3 + i, e.s_max);
        for (int j = 0; j < 3; ++j) b.constant(i, 3 + j, F0(i, j));
      }
      for (int a = 0; a < 4; ++a) {
        if (!free_in(e, a)) continue;
        for (int c = 0; c < 3; ++c)
          for (int j = 0; j < 3; ++j) b.coef(uvar(e.v[a], c), c, 3 + j, ell * e.G(a, j));
      }
      b.finish();
      blocks.push_back(std::move(b));
    }
    if (e.lower) {
      lower_block[size_t(k)] = int(blocks.size());
      // S = sym(R^T F) - s_min I; (R^T F)(i, j) = sum_c R(c, i) F(c, j).
      const Mat3& R = e.frame;
      const Mat3 S0 = 0.5 * (R.transpose() * F0 + F0.transpose() * R) - e.s_min * Mat3::Identity();
      Block b;
      b.size = 3;
      for (int i = 0; i < 3; ++i)
        for (int j = i; j < 3; ++j) b.constant(i, j, S0(i, j));
      for (int a = 0; a < 4; ++a) {
        if (!free_in(e, a)) continue;
        for (int c = 0; c < 3; ++c)
          for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j)
              b.coef(uvar(e.v[a], c), i, j, 0.5 * ell * (R(c, i) * e.G(a, j) + R(c, j) * e.G(a, i)));
      }
      b.finish();
      blocks.push_back(std::move(b));
    }
  }
  if (!rows.empty()) {
    Block b;
    b.lp = true;
    for (int k : rows) {
      const LinearRow& r = p.rows[k];
      double norm2 = 0;
      for (const auto& t : r.terms)
        if (!p.fixed[t.point]) norm2 += t.coef.squaredNorm();
      const double v0 = row_value(r, p.target);
      for (int side = 0; side < 2; ++side) {
        const double bound = side == 0 ? r.lo : r.hi;
        if (!std::isfinite(bound)) continue;
        const double sign = side == 0 ? 1.0 : -1.0;  // lo: value - lo; hi: hi - value
        // Each side divided by max(ell |c|, |v0 - bound|): a unit coefficient per ell of motion,
        // or, for a side far from the targets (glue's other side), a constant of 1.
        const double s = 1.0 / std::max(ell * std::sqrt(norm2), std::abs(v0 - bound));
        const int j = b.size++;
        b.constant(j, j, sign * (v0 - bound) * s);
        for (const auto& t : r.terms) {
          if (p.fixed[t.point]) continue;
          for (int c = 0; c < 3; ++c) b.coef(uvar(t.point, c), j, j, sign * ell * t.coef[c] * s);
        }
      }
    }
    b.finish();
    blocks.push_back(std::move(b));
  }

  // 5. SDPA. Silent unless verbose; no result file. Its rError() calls exit(), so the input above
  //    must be consistent (indices in range, each entry once, upper triangle).
  std::lock_guard<std::mutex> lock(sdpa_mutex);
  CoutCapture capture;
  auto sdpa = std::make_unique<SDPA>();
  sdpa->setDisplay(settings_.verbose ? stderr : nullptr);
  sdpa->setResultFile(nullptr);
  sdpa->setParameterType(SDPA::PARAMETER_DEFAULT);
  sdpa->setParameterMaxIteration(std::max(1, settings_.max_iterations));
  sdpa->setParameterEpsilonStar(eps);
  sdpa->setParameterEpsilonDash(eps);
  // SDPA stops with dUNBD once the dual objective passes upperBound (default 1e5): the cost
  // estimate can understate the objective by orders of magnitude (see choose_cost_weight), so the
  // bound is raised well above it. Our objective is >= 0; the lower bound keeps its default scale.
  sdpa->setParameterUpperBound(1e12);
  sdpa->setParameterLowerBound(-1e5);

  const int m = 4 * nA + nB;
  sdpa->inputConstraintNumber(m);
  sdpa->inputBlockNumber(int(blocks.size()));
  for (int l = 0; l < int(blocks.size()); ++l) {
    sdpa->inputBlockSize(l + 1, blocks[l].lp ? -blocks[l].size : blocks[l].size);
    sdpa->inputBlockType(l + 1, blocks[l].lp ? SDPA::LP : SDPA::SDP);
  }
  sdpa->initializeUpperTriangleSpace();
  for (int a = 0; a < nA; ++a) sdpa->inputCVec(tvar(a), w / kappa);  // = sqrt(w)
  for (int b = 0; b < nB; ++b) sdpa->inputCVec(mvar(b), w / kappa);
  for (int l = 0; l < int(blocks.size()); ++l)
    for (const auto& e : blocks[l].entries) sdpa->inputElement(e.k, l + 1, e.i + 1, e.j + 1, e.v);
  blocks.clear();
  blocks.shrink_to_fit();
  sdpa->initializeUpperTriangle();
  sdpa->initializeSolve();
  sdpa->solve();  // no per-iteration callback: see the top of this file

  const SDPA::PhaseType phase = sdpa->getPhaseValue();
  rep.iterations = sdpa->getIteration();
  const double* y = sdpa->getResultXVec();
  Points xs = p.target;
  for (int a = 0; a < nA; ++a)
    for (int c = 0; c < 3; ++c) xs(active[a], c) += ell * y[3 * a + c];
  const bool finite = xs.allFinite();
  const double pobj = sdpa->getPrimalObj(), dobj = sdpa->getDualObj();
  const double rel_gap = std::abs(pobj - dobj) / std::max(1.0, 0.5 * (std::abs(pobj) + std::abs(dobj)));
  const double perr = sdpa->getPrimalError(), derr = sdpa->getDualError();
  if (phase == SDPA::pdOPT && finite) {
    // Y prices SDPA's objective, w * objective / (mbar ell^2), and ipm's duals price half the
    // objective: the same units after this factor (the block is S itself, unscaled)
    const double to_ipm = mbar * ell * ell / (2 * w);
    lower_z_.assign(p.elements.size(), Mat3::Zero());
    for (size_t k = 0; k < p.elements.size(); ++k) {
      if (lower_block[k] < 0) continue;
      const double* Y = sdpa->getResultYMat(lower_block[k] + 1);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) lower_z_[k](i, j) = to_ipm * Y[3 * i + j];
    }
    solved_ = &p;
  }
  sdpa.reset();
  const std::string said = capture.messages();
  if (settings_.verbose && !said.empty()) std::fprintf(stderr, "sdpa: %s\n", said.c_str());

  char detail[256];
  std::snprintf(detail, sizeof detail,
                "SDPA phase %s after %d iterations (relative gap %.2e, primal error %.2e, dual error %.2e; "
                "epsilonStar %.0e, weight %.3g, SDPA objective %.3g)",
                phase_name(phase), rep.iterations, rel_gap, perr, derr, eps, w, pobj);
  std::string msg = detail;
  if (!said.empty()) msg += "; SDPA said: " + said;

  SolveStatus status = SolveStatus::NumericalFailure;
  bool keep = false;  // write SDPA's positions into x
  switch (phase) {
    case SDPA::pdOPT:
      status = SolveStatus::Optimal;
      keep = true;
      break;
    case SDPA::pFEAS:
    case SDPA::pdFEAS:
      // Stopped short of the tolerance with a (primal) feasible iterate: near-optimal, kept.
      keep = true;
      [[fallthrough]];
    case SDPA::dFEAS:
    case SDPA::noINFO:
      status = rep.iterations >= settings_.max_iterations ? SolveStatus::IterationLimit : SolveStatus::NumericalFailure;
      break;
    // SDPA 7.3 solves the standard form internally and reverses the phase for the caller
    // (REVERSE_PRIMAL_DUAL), but not consistently: seen here, with "p" our problem (getPrimalObj
    // is c^T y, getPrimalError our LMIs' residual) for pFEAS/dFEAS and pUNBD/dUNBD,
    //   our problem infeasible by SDPA's rho test -> pFEAS_dINF (tetrahedron with 3 points fixed),
    //   our problem infeasible by the objective bound -> dUNBD (y1 >= 1, -y1 >= 0),
    //   our problem unbounded below -> pUNBD (min y1 s.t. y2 - y1 >= 0).
    case SDPA::pFEAS_dINF:
    case SDPA::pdINF:
    case SDPA::dUNBD:
      status = SolveStatus::Infeasible;
      break;
    case SDPA::pINF_dFEAS:
    case SDPA::pUNBD:
      // An unbounded objective, which sum m |x - x*|^2 >= 0 cannot be.
      status = SolveStatus::NumericalFailure;
      msg += "; SDPA reports the objective unbounded, which it cannot be";
      break;
  }
  if (keep && finite) {
    x = xs;
  } else if (keep) {
    status = SolveStatus::NumericalFailure;
    msg += "; non-finite solution, targets kept";
  }

  rep.wall_s = seconds_since(t0);
  const ProblemCheck c = check_problem(p, x);
  TracePoint tp{};
  tp.wall_s = rep.wall_s;
  tp.max_violation = c.max_violation;
  tp.flipped = c.flipped;
  tp.objective = c.objective;
  tp.primal_residual = perr;
  tp.dual_residual = derr;
  tp.gap = rel_gap;
  rep.trace.push_back(tp);
  return finish(status, msg);
}

std::unique_ptr<ProjectionSolver> make_sdpa_solver(const SolverSettings& s) { return std::make_unique<SdpaSolver>(s); }

}  // namespace taut
