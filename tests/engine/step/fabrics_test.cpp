// Material presets (issue 22, part 7): the fit of Taut's linear cloth to the measured fabrics, and
// a cantilever bending-length test per preset (the textile standard, Peirce 1930 / ASTM D1388).
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "bench/fixtures.hpp"
#include "engine/step/fabrics.hpp"
#include "engine/step/step.hpp"

using namespace taut;

namespace {

// The heavy elastica: a strip of bending length c (B / w = c^3) held level at s = 0 and free at
// s = L bends as phi'' = -(L - s) cos(phi) / c^3, phi(0) = 0, phi'(L) = 0 (phi the slope below
// level). Shoots on phi'(0) by bisection, RK4 with 2000 steps; returns the chord's angle to the
// tip below level, radians. Exact to about 1e-7 rad here (halving the step changes nothing at that
// level), so it is the reference the simulated strips are compared with.
double elastica_chord_angle(double L, double c) {
  const int n = 2000;
  const double h = L / n, c3 = c * c * c;
  auto shoot = [&](double k, double* angle) {
    // y = (phi, phi', x, z)
    std::array<double, 4> y{0, k, 0, 0};
    auto f = [&](double s, const std::array<double, 4>& u) {
      return std::array<double, 4>{u[1], -(L - s) * std::cos(u[0]) / c3, std::cos(u[0]), std::sin(u[0])};
    };
    for (int i = 0; i < n; ++i) {
      const double s = i * h;
      std::array<double, 4> k1 = f(s, y), t;
      for (int j = 0; j < 4; ++j) t[j] = y[j] + h / 2 * k1[j];
      std::array<double, 4> k2 = f(s + h / 2, t);
      for (int j = 0; j < 4; ++j) t[j] = y[j] + h / 2 * k2[j];
      std::array<double, 4> k3 = f(s + h / 2, t);
      for (int j = 0; j < 4; ++j) t[j] = y[j] + h * k3[j];
      std::array<double, 4> k4 = f(s + h, t);
      for (int j = 0; j < 4; ++j) y[j] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    }
    if (angle) *angle = std::atan2(y[3], y[2]);
    return y[1];
  };
  double lo = 0, hi = L * L / (2 * c3);  // phi'(L) < 0 at lo, >= 0 at hi (cos <= 1)
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (lo + hi);
    (shoot(mid, nullptr) < 0 ? lo : hi) = mid;
  }
  double angle = 0;
  shoot(0.5 * (lo + hi), &angle);
  return angle;
}

// The bending length whose elastica of length L ends at chord angle `angle` (bisection on c; the
// angle falls as c grows).
double elastica_bending_length(double L, double angle) {
  double lo = L / 4, hi = 4 * L;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (elastica_chord_angle(L, mid) > angle ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

struct Cantilever {
  double chord_angle;  // radians below level, clamp to tip, along the strip's middle
  int steps;
  double speed;  // the largest vertex speed at the end, m/s
};

// A strip of `cloth` of free length L (the standard's overhang) and width `width`: an equilateral
// mesh (ny rows, a multiple of 4, so that the middle row is unshifted) of nx edges along L, in the
// XZ plane under gravity along -y. The vertices up to the clamp
// line x = L / nx are pinned, which holds the strip level there. Run from flat until the largest
// speed falls below 1e-6 m/s.
Cantilever cantilever(const ClothParams& cloth, double L, double width, int nx) {
  const double h = L / nx;
  const int ny = 4 * std::max(1, int(std::lround(width / (h * std::sqrt(3.0) / 2) / 4)));
  SimDef d;
  MaterialDef m;
  m.name = "fabric";
  m.cloth = cloth;
  m.damping.mass = 10.0;
  d.materials.push_back(m);
  MeshDef md;
  md.name = "strip";
  md.source = MeshSource::File;
  md.file.mesh = equilateral_mesh(h, nx + 1, ny);  // rows along x, turned into the XZ plane
  md.file.mesh.x.col(2) = md.file.mesh.x.col(1);
  md.file.mesh.x.col(1).setZero();
  d.meshes.push_back(md);
  d.dt = 0.02;
  d.newton.tolerance = 1e-9;  // m/s: a static answer to well below the figures compared
  d.newton.max_iterations = 200;
  d.substeps.enabled = false;
  PinDef pin;
  pin.name = "clamp";
  const int row = nx + 2;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= (j % 2 ? 0 : 1); ++i) pin.vertices.push_back(j * row + i);
  d.pins.push_back(pin);
  const Model model = build_model(d);
  State st = initial_state(model);
  Stepper stepper(model);
  Cantilever out{0, 0, 0};
  for (int k = 0; k < 3000; ++k) {
    stepper.step(model, st);
    out.steps = k + 1;
    out.speed = 0;
    for (int v = 0; v < int(st.v.rows()); ++v) out.speed = std::max(out.speed, st.v.row(v).norm());
    if (out.speed < 1e-6) break;
  }
  const int mid = ny / 2;  // an unshifted row
  const Vec3 clamp = st.x.row(mid * row + 1).transpose(), tip = st.x.row(mid * row + nx + 1).transpose();
  out.chord_angle = std::atan2(clamp.y() - tip.y(), tip.x() - clamp.x());
  return out;
}

constexpr double kDeg = std::numbers::pi / 180;

}  // namespace

TEST_CASE("fabrics: the elastica reference gives the standard's 41.5 degrees at an overhang of twice c", "[fabrics]") {
  // Peirce's cantilever: a strip whose overhang is twice its bending length bends to 41.5 degrees
  CHECK(elastica_chord_angle(2.0, 1.0) / kDeg == Approx(41.5).margin(0.05));
  CHECK(elastica_bending_length(0.04, elastica_chord_angle(0.04, 0.017)) == Approx(0.017).epsilon(1e-6));
}

TEST_CASE("fabrics: an isotropic linear fabric is fitted exactly", "[fabrics]") {
  // a made-up specimen whose measured law is Taut's own, stretch 300 and shear 40 N/m, with every
  // bending sample 4 B: the fit must return them with no residual
  MeasuredFabric f;
  f.name = "test";
  f.density = 0.2;
  for (auto& row : f.stretching) row = {150.0, 0.0, 150.0, 20.0};
  for (auto& row : f.bending) row.fill(4 * 7e-6);
  const FabricFit fit = fit_fabric(f);
  CHECK(fit.cloth.density == 0.2);
  CHECK(fit.cloth.stretch == Approx(300.0).epsilon(1e-12));
  CHECK(fit.cloth.shear == Approx(40.0).epsilon(1e-12));
  CHECK(fit.membrane_residual < 1e-12);
  CHECK(fit.cloth.bend == Approx(7e-6).epsilon(1e-12));
  CHECK(fit.bending_spread == Approx(0.0).margin(1e-12));
}

TEST_CASE("fabrics: every preset is a valid cloth with the measured density", "[fabrics]") {
  REQUIRE(measured_fabrics().size() == 10);
  for (const MeasuredFabric& f : measured_fabrics()) {
    INFO(f.name);
    const FabricFit fit = fit_fabric(f);
    CHECK(fit.cloth.density == f.density);
    CHECK(fit.cloth.stretch > 0);
    CHECK(fit.cloth.shear > 0);
    CHECK(fit.cloth.bend > 0);
    CHECK(std::isfinite(fit.membrane_residual));
    CHECK(find_fabric(f.name) == &f);
  }
  CHECK(find_fabric("no-such-fabric") == nullptr);
}

TEST_CASE("fabrics: each preset's cantilever gives its bending length", "[fabrics][slow]") {
  // The standard's test (ASTM D1388): a strip 25 mm wide whose overhang L is twice its bending
  // length c = (B / (density g))^(1/3) bends down to 41.5 degrees. Each preset's strip is run to
  // rest on equilateral meshes of 20 and 40 edges along L, and the bending length the elastica
  // gives for each chord angle is extrapolated to zero edge length (Richardson, first order: the
  // clamp's discretisation; measured 4.3% short at 20 edges and 2.4% at 40 for gray-interlock).
  // 1.5% of c is what is left after that: hinge bending's anticlastic relief on a strip about as
  // wide as it is long (the equilateral mesh's hinges behave as a plate of Poisson ratio 1/3) and
  // the second-order error. A B wrong by a factor of 3 (the weight Taut used before) is 44% of c.
  for (const MeasuredFabric& f : measured_fabrics()) {
    const ClothParams cloth = fit_fabric(f).cloth;
    const double c = bending_length(cloth), L = 2 * c, width = 0.025;
    const Cantilever coarse = cantilever(cloth, L, width, 20), fine = cantilever(cloth, L, width, 40);
    REQUIRE(coarse.speed < 1e-6);
    REQUIRE(fine.speed < 1e-6);
    const double c20 = elastica_bending_length(L, coarse.chord_angle),
                 c40 = elastica_bending_length(L, fine.chord_angle);
    const double extrapolated = 2 * c40 - c20;
    INFO(f.name << ": c " << c * 100 << " cm; chord at 40 edges " << fine.chord_angle / kDeg << " deg (elastica "
                << elastica_chord_angle(L, c) / kDeg << "); c from 20 and 40 edges " << c20 * 100 << ", " << c40 * 100
                << " cm, extrapolated " << extrapolated * 100 << " cm");
    CHECK(std::abs(c40 - c) < std::abs(c20 - c));  // converging
    CHECK(extrapolated == Approx(c).epsilon(0.015));
  }
}
