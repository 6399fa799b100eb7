#include "engine/dynamics/backward_euler.hpp"
#include "engine/stop.hpp"

#include "engine/blas.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace taut {

namespace {

// A chord iteration must shrink the update to at most this fraction of the last one. At 0.5 the
// update left to go after it, ratio / (1 - ratio) of its own, is at most the update itself, so the
// update test means what it means after a Newton iteration. On hanging_cloth 0.7 and 0.85
// factorised 13% and 20% less than 0.5 and took more iterations, for no clear gain in time.
constexpr double kChordContraction = 0.5;

// Below this many elements a parallel loop costs more than it saves: waking the OpenMP workers,
// and their spinning afterwards while CHOLMOD runs, measured slower than one thread on 2k triangles.
constexpr int kParallelElements = 20000;

// newton.extrapolate: the longest step, in Newton steps, and the share of the slope's predicted
// decrease that a step must reach for the next doubling to be tried. A quadratic model whose
// curvature is right reaches half of it at t = 1, so 0.9 means the curvature along the step is
// under a fifth of the model's. On ball_hits_cloth's first 32 steps a cap of 16, 64 and 1,024 gave
// the same iterations.
constexpr double kMaxExtrapolation = 16;
constexpr double kExtrapolationShare = 0.9;

template <size_t N>
void gather(const Points& x, const std::array<int, N>& v, Vec3 (&out)[N]) {
  for (size_t i = 0; i < N; ++i) out[i] = x.row(v[i]).transpose();
}

template <size_t N>
Eigen::Matrix<double, 3 * N, 1> local_delta(const Points& x, const Points& x0, const std::array<int, N>& v) {
  Eigen::Matrix<double, 3 * N, 1> d;
  for (size_t i = 0; i < N; ++i) d.template segment<3>(3 * i) = (x.row(v[i]) - x0.row(v[i])).transpose();
  return d;
}

}  // namespace

BackwardEuler::BackwardEuler(const Model& model) {
  limit_blas_threads();
  const int n = model.num_vertices();
  dof_.assign(n, -1);
  for (int i = 0; i < n; ++i)
    if (!model.pinned[i]) {
      dof_[i] = ndof_;
      ndof_ += 3;
    }
  alpha_ = Eigen::VectorXd::Zero(n);
  for (const auto& mesh : model.meshes)
    alpha_.segment(mesh.first_vertex, mesh.num_vertices).setConstant(model.materials[mesh.material].damping.mass);
  tri_g_.resize(model.tris.size());
  tri_H_.resize(model.tris.size());
  tet_g_.resize(model.tets.size());
  tet_H_.resize(model.tets.size());
  if (model.newton.exact_hessian) {
    tri_drop_.resize(model.tris.size());
    tet_proj_.resize(model.tets.size());
  }
  if (model.stiffness_damping) {
    tri_K0_.resize(model.tris.size());
    tet_K0_.resize(model.tets.size());
  }
  hinge_g_.resize(model.hinges.size());
  hinge_H_.resize(model.hinges.size());
  const Vec3 dummy[4] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};  // the Hessian is constant
  for (size_t e = 0; e < model.hinges.size(); ++e) hinge_energy(model.hinges[e], dummy, nullptr, &hinge_H_[e]);
}

double BackwardEuler::objective(const Model& model, const Points& x, Want want) {
  const bool derivatives = want != Want::value, hessians = want == Want::hessian;
  const double h = h_;
  double inertia = 0, damping = 0;
  for (int i = 0; i < model.num_vertices(); ++i) {
    inertia += model.mass[i] / (2 * h * h) * (x.row(i) - xhat_.row(i)).squaredNorm();
    damping += alpha_[i] * model.mass[i] / (2 * h) * (x.row(i) - x0_.row(i)).squaredNorm();
  }
  const int nt = int(model.tris.size()), nk = int(model.tets.size()), nh = int(model.hinges.size());
  // Per-element energies, summed in element order afterwards: an OpenMP reduction's per-thread
  // partial sums made the energy the line search compares depend on the number of threads.
  energy_.assign(size_t(nt + nk), 0.0);
#pragma omp parallel for schedule(static) if (nt + nk > kParallelElements)
  for (int e = 0; e < nt; ++e) {
    double& elastic = energy_[size_t(e)];
    const TriElement& el = model.tris[e];
    Vec3 q[3];
    gather(x, el.v, q);
    elastic += membrane_energy(q, el.rest, model.membrane[el.material], derivatives ? &tri_g_[e] : nullptr,
                               hessians ? &tri_H_[e] : nullptr, true,
                               hessians && !tri_drop_.empty() ? &tri_drop_[e] : nullptr);
    const double beta = model.materials[el.material].damping.stiffness;
    if (beta > 0) {
      const Vec9 d = local_delta(x, x0_, el.v);
      const Vec9 Kd = tri_K0_[e] * d;
      elastic += beta / (2 * h) * d.dot(Kd);
      if (derivatives) tri_g_[e] += beta / h * Kd;
      if (hessians) tri_H_[e] += beta / h * tri_K0_[e];
    }
  }
#pragma omp parallel for schedule(static) if (nt + nk > kParallelElements)
  for (int e = 0; e < nk; ++e) {
    double& elastic = energy_[size_t(nt + e)];
    const TetElement& el = model.tets[e];
    Vec3 q[4];
    gather(x, el.v, q);
    elastic += tet_energy(q, el.rest, model.elastic[el.material], derivatives ? &tet_g_[e] : nullptr,
                          hessians ? &tet_H_[e] : nullptr);
    // with the exact Hessian first, a tetrahedron's projection (a 12 x 12 eigenproblem, most of a
    // solid's Newton iteration) waits until an iteration needs it (project_tets)
    if (hessians && tet_proj_.empty()) project_psd(tet_H_[e]);
    const double beta = model.materials[el.material].damping.stiffness;
    if (beta > 0) {
      const Vec12 d = local_delta(x, x0_, el.v);
      const Vec12 Kd = tet_K0_[e] * d;
      elastic += beta / (2 * h) * d.dot(Kd);
      if (derivatives) tet_g_[e] += beta / h * Kd;
      if (hessians) tet_H_[e] += beta / h * tet_K0_[e];
    }
  }
  if (hessians) tets_projected_ = false;
  double elastic = 0;
  for (const double u : energy_) elastic += u;
  for (int e = 0; e < nh; ++e) {
    Vec3 q[4];
    gather(x, model.hinges[e].v, q);
    elastic += hinge_energy(model.hinges[e], q, derivatives ? &hinge_g_[e] : nullptr, nullptr);
  }

  if (derivatives) {
    grad_.setZero(ndof_);
    for (int i = 0; i < model.num_vertices(); ++i)
      if (dof_[i] >= 0)
        grad_.segment<3>(dof_[i]) +=
            model.mass[i] * ((x.row(i) - xhat_.row(i)) / (h * h) + alpha_[i] / h * (x.row(i) - x0_.row(i))).transpose();
    auto scatter = [&](const auto& v, const auto& g) {
      for (size_t a = 0; a < v.size(); ++a)
        if (dof_[v[a]] >= 0) grad_.segment<3>(dof_[v[a]]) += g.template segment<3>(3 * a);
    };
    for (int e = 0; e < nt; ++e) scatter(model.tris[e].v, tri_g_[e]);
    for (int e = 0; e < nk; ++e) scatter(model.tets[e].v, tet_g_[e]);
    for (int e = 0; e < nh; ++e) scatter(model.hinges[e].v, hinge_g_[e]);
  }
  return inertia + damping + elastic;
}

void BackwardEuler::assemble(const Model& model, bool exact) {
  // Only the upper triangle is stored: CHOLMOD reads no more (stype 1), half the entries halve
  // the adding, and CHOLMOD's permuted transpose of an upper triangle measured half the time of a
  // lower one's. The first call builds the pattern from triplets and records, for each run of up
  // to three entries that one 3 x 3 block adds to one column (contiguous there, since a vertex's
  // unknowns are consecutive), where the run starts in the value array; later calls add straight
  // into those runs, in the same order. Every block is added even when zero, so the pattern (and
  // CHOLMOD's analysis) never changes. The mass and bending terms come first and do not change
  // while dt does not: their sum is kept and copied in, instead of added again.
  const bool first = slot_.empty();
  std::vector<std::pair<int, int>> runs;  // first call: (row, column) where each run starts
  const bool have_base = !first && base_h_ == h_;
  if (first)
    triplets_.clear();
  else if (have_base)
    std::copy(base_.begin(), base_.end(), H_.valuePtr());
  else
    std::fill(H_.valuePtr(), H_.valuePtr() + H_.nonZeros(), 0.0);
  size_t k = have_base ? base_runs_ : 0;
  double* values = H_.valuePtr();
  // block (ra, cb) of rows ra..ra+2 and columns cb..cb+2, entries B(r, c); its upper part only
  auto block = [&](int ra, int cb, const auto& B) {
    if (ra > cb) return;
    for (int c = 0; c < 3; ++c) {
      const int r1 = ra == cb ? c + 1 : 3;
      if (first) {
        for (int r = 0; r < r1; ++r) triplets_.emplace_back(ra + r, cb + c, B(r, c));
        runs.emplace_back(ra, cb + c);
      } else {
        double* v = values + slot_[k++];
        for (int r = 0; r < r1; ++r) v[r] += B(r, c);
      }
    }
  };
  auto add = [&](const auto& v, const auto& H) {
    for (size_t a = 0; a < v.size(); ++a) {
      const int ra = dof_[v[a]];
      if (ra < 0) continue;
      for (size_t b = 0; b < v.size(); ++b) {
        const int cb = dof_[v[b]];
        if (cb >= 0) block(ra, cb, H.template block<3, 3>(3 * a, 3 * b));
      }
    }
  };
  if (!have_base) {
    const double h = h_;
    for (int i = 0; i < model.num_vertices(); ++i)
      if (dof_[i] >= 0) {
        const double d = model.mass[i] * (1.0 / (h * h) + alpha_[i] / h);
        block(dof_[i], dof_[i], (d * Mat3::Identity()).eval());
      }
    for (size_t e = 0; e < model.hinges.size(); ++e) add(model.hinges[e].v, hinge_H_[e]);
    if (!first) {
      base_.assign(H_.valuePtr(), H_.valuePtr() + H_.nonZeros());
      base_h_ = h_;
      base_runs_ = k;
    }
  }
  Mat9 He;
  for (size_t e = 0; e < model.tris.size(); ++e) {
    if (!exact || tri_drop_.empty()) {
      add(model.tris[e].v, tri_H_[e]);
      continue;
    }
    He = tri_H_[e];
    const Mat3& N = tri_drop_[e];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) He.block<3, 3>(3 * a, 3 * b).diagonal().array() += N(a, b);
    add(model.tris[e].v, He);
  }
  if (!exact) project_tets(model);
  for (size_t e = 0; e < model.tets.size(); ++e) {
    add(model.tets[e].v, exact || tet_proj_.empty() ? tet_H_[e] : tet_proj_[e]);
  }
  if (!first) return;
  H_.resize(ndof_, ndof_);
  H_.setFromTriplets(triplets_.begin(), triplets_.end());
  H_.makeCompressed();
  slot_.resize(runs.size());
  for (size_t t = 0; t < runs.size(); ++t) {
    const auto [r, c] = runs[t];
    const int* begin = H_.innerIndexPtr() + H_.outerIndexPtr()[c];
    const int* end = H_.innerIndexPtr() + H_.outerIndexPtr()[c + 1];
    // a run starts at its block's row 0 in this column
    slot_[t] = int(std::lower_bound(begin, end, r) - H_.innerIndexPtr());
  }
  triplets_ = {};
}

void BackwardEuler::project_tets(const Model& model) {
  if (tet_proj_.empty() || tets_projected_) return;
  const double h = h_;
#pragma omp parallel for schedule(static) if (int(model.tets.size()) > kParallelElements)
  for (int e = 0; e < int(model.tets.size()); ++e) {
    // tet_H_ is the exact elastic Hessian plus the (PSD) stiffness damping term: project the first
    Mat12& P = tet_proj_[size_t(e)];
    const double beta = model.materials[model.tets[e].material].damping.stiffness;
    P = tet_H_[size_t(e)];
    if (beta > 0) P -= beta / h * tet_K0_[size_t(e)];
    project_psd(P);
    if (beta > 0) P += beta / h * tet_K0_[size_t(e)];
  }
  tets_projected_ = true;
}

bool BackwardEuler::factorize() {
  if (!analysed_) {
    llt_.setMode(Eigen::CholmodAuto);  // CHOLMOD picks simplicial or supernodal by the pattern
    with_serial_library([&] { llt_.analyzePattern(H_); });
    analysed_ = true;
  }
  with_serial_library([&] { llt_.factorize(H_); });
  return llt_.info() == Eigen::Success;
}

// Newton's loop with its line search and convergence tests; the iterate, the objective and the
// report are shared by every part, so it stays one function.
NewtonReport BackwardEuler::solve(const Model& model, const Points& x0, const Points& v0, const Points& target,
                                  Points& x) {
  NewtonReport rep;
  h_ = model.dt;
  x0_ = x0;
  xhat_ = x0 + h_ * v0;
  xhat_.rowwise() += (h_ * h_ * model.gravity).transpose();

  if (model.stiffness_damping) {
    // K_e(x0): projected elastic Hessians at the start of the step
    for (size_t e = 0; e < model.tris.size(); ++e) {
      Vec3 q[3];
      gather(x0, model.tris[e].v, q);
      membrane_energy(q, model.tris[e].rest, model.membrane[model.tris[e].material], nullptr, &tri_K0_[e], true);
    }
    for (size_t e = 0; e < model.tets.size(); ++e) {
      Vec3 q[4];
      gather(x0, model.tets[e].v, q);
      tet_energy(q, model.tets[e].rest, model.elastic[model.tets[e].material], nullptr, &tet_K0_[e]);
      project_psd(tet_K0_[e]);
    }
  }

  // Start from the inertial prediction, or from the start positions where their incremental
  // potential is lower (pinned vertices at their targets in both). The membrane energy is not
  // convex: from a prediction that drags a sheet far from its pins (a large dt), Newton can end
  // in a folded local minimum above the start's energy; from the lower of the two, the step's
  // potential never ends above the start's, so the step cannot gain energy that way.
  Points trial = x0;
  x = xhat_;
  for (int i = 0; i < model.num_vertices(); ++i)
    if (dof_[i] < 0) x.row(i) = trial.row(i) = target.row(i);
  if (ndof_ == 0) {
    rep.converged = true;
    return rep;
  }
  if (objective(model, trial, Want::value) < objective(model, x, Want::value)) x = trial;
  double G = objective(model, x, Want::gradient);

  Eigen::VectorXd d, kept_grad;
  Points longer_trial;
  // A factor is reused (a chord iteration: the last factorised Hessian with the current gradient)
  // while the iterations it drives shrink the update by kChordContraction or more; otherwise the
  // next iteration factorises afresh. The first iteration of a step always factorises: the last
  // step's factor, tried, needed more factorisations in all (the strain stage moves the start).
  const double rho = model.newton.reuse_factor ? kChordContraction : 0.0;
  bool factor_current = false;   // llt_ holds a factor from this step
  bool reuse = false;            // the next iteration may use it
  bool force_projected = false;  // the next iteration skips the exact Hessian
  double last_update = 0;
  for (int it = 0; it < model.newton.max_iterations; ++it) {
    check_stop();
    rep.iterations = it + 1;
    const bool chord = reuse && factor_current;
    bool solved = false;  // d already holds this iteration's direction
    bool used_exact = false;
    if (!chord) {
      objective(model, x, Want::hessian);
      bool factored = false;
      if (model.newton.exact_hessian && !force_projected) {
        // an indefinite Hessian is an expected outcome here, not an error worth CHOLMOD's warning
        const int print = llt_.cholmod().print;
        llt_.cholmod().print = 0;
        assemble(model, true);
        factored = factorize();
        llt_.cholmod().print = print;
        if (factored) {
          // CHOLMOD's simplicial LDL^T (its choice for small systems) accepts an indefinite
          // matrix, so the factorisation's success is not enough: the exact Hessian is used only
          // if its direction descends. (Forcing LL^T instead made a 2e11 Pa bar's line search fail.)
          with_serial_library([&] { d = llt_.solve(-grad_); });
          factored = solved = used_exact = d.allFinite() && grad_.dot(d) < 0;
        }
      }
      force_projected = false;
      if (!factored) {
        rep.projected_factorisations++;
        assemble(model, false);
        factored = factorize();
      }
      if (!factored) {
        rep.failure = "sparse Cholesky factorisation failed (matrix not positive definite)";
        break;
      }
      rep.factorisations++;
      factor_current = true;
    }
    if (!solved) with_serial_library([&] { d = llt_.solve(-grad_); });
    if (!d.allFinite()) {
      rep.failure = "Newton direction is not finite";
      break;
    }
    rep.update = d.cwiseAbs().maxCoeff() / h_;
    const double slope = grad_.dot(d);  // < 0 for a descent direction
    // backtracking line search (Armijo)
    double t = 1.0, Gt = 0;
    bool accepted = false;
    for (int cut = 0; cut < 40; ++cut, t *= 0.5) {
      trial = x;
      for (int i = 0; i < model.num_vertices(); ++i)
        if (dof_[i] >= 0) trial.row(i) += t * d.segment<3>(dof_[i]).transpose();
      Gt = objective(model, trial, Want::gradient);
      if (std::isfinite(Gt) && Gt <= G + 1e-4 * t * slope) {
        accepted = true;
        break;
      }
      rep.line_search_cuts++;
    }
    if (!accepted && (chord || used_exact)) {
      // the old factor, or the exact Hessian (near roundoff, on very stiff materials), gave no
      // decrease here: try again at x with a fresh factor of the projected Hessian
      reuse = false;
      force_projected = used_exact;
      objective(model, x, Want::gradient);
      --it;
      continue;
    }
    if (!accepted) {
      // no representable decrease left: converged to roundoff if the predicted decrease is negligible
      if (-slope <= 1e-12 * std::max(1.0, std::abs(G))) {
        rep.converged = true;
      } else {
        rep.failure = "line search found no decrease";
      }
      break;
    }
    // The projected Hessian drops the negative curvature of compressed elements, so along its
    // direction the potential can fall almost linearly: a sheet sliding off a buckling saddle
    // then moves by about the same small step for dozens of iterations (ball_hits_cloth's step
    // 7: 50 iterations, each lowering G by about its slope). Longer steps along the same
    // direction cost an evaluation of G each, not a factorisation.
    if (model.newton.extrapolate && t == 1.0 && !used_exact && !chord) {
      double reached = 1.0;
      while (reached < kMaxExtrapolation && Gt - G <= kExtrapolationShare * reached * slope) {
        const double longer = 2 * reached;
        longer_trial = x;
        for (int i = 0; i < model.num_vertices(); ++i)
          if (dof_[i] >= 0) longer_trial.row(i) += longer * d.segment<3>(dof_[i]).transpose();
        kept_grad = grad_;
        const double Gl = objective(model, longer_trial, Want::gradient);
        if (!std::isfinite(Gl) || Gl >= Gt) {
          grad_.swap(kept_grad);  // the gradient at trial, the step kept
          break;
        }
        trial.swap(longer_trial);
        Gt = Gl;
        reached = longer;
      }
      if (reached > 1.0) {
        t = reached;
        rep.extrapolations++;
      }
    }
    x.swap(trial);
    G = Gt;
    // a chord iteration that did not contract enough is not evidence of convergence
    const double ratio = chord ? rep.update * t / last_update : 0.0;
    const bool contracting = !chord || ratio <= rho;
    reuse = rho > 0 && t == 1.0 && contracting;
    last_update = rep.update * t;
    if (!contracting) continue;
    // a chord iteration contracting by `ratio` leaves about ratio / (1 - ratio) of its update to go
    const double left = rep.update * t * std::max(1.0, ratio / (1.0 - ratio));
    if (left < model.newton.tolerance) {
      rep.converged = true;
      break;
    }
    // sliding along a nearly flat valley (cloth buckling, where the projected Hessian overestimates
    // the curvature): Newton's own estimate of what is left to gain, -slope / 2, is negligible
    if (-0.5 * slope < model.newton.decrease_tolerance * G) {
      rep.converged = true;
      rep.stationary = true;
      break;
    }
  }
  rep.objective = G;
  // Out of iterations is not a failure: every iterate lowered G, so x is a consistent (if less
  // accurate) implicit step. The report says so (converged = false, the last update).
  rep.capped = !rep.converged && rep.failure.empty();
  if (model.newton.max_iterations == 1 && rep.capped) {
    rep.capped = false;
    rep.linearised = true;
  }
  return rep;
}

}  // namespace taut
