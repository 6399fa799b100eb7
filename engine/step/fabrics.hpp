#pragma once
// Material presets from measured fabrics (issue 22): the ten specimens of Wang, Ramamoorthi and
// O'Brien 2011, "Data-driven elastic models for cloth: modeling and measurement", in the form the
// ARCSim simulator ships them (materials/*.json), and Taut's linear cloth fitted to each. The
// measured numbers are kept as published; the fit is computed from them here, so that it can be
// checked and changed in one place (docs/scenes.md, "Material presets").
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "engine/step/model.hpp"

namespace taut {

struct MeasuredFabric {
  std::string name;     // ARCSim's file name, e.g. "11oz-black-denim"
  std::string garment;  // what the specimen is used for, as the data set lists it
  std::string fibre;    // its fibre content
  double density;       // kg/m^2
  // Membrane stiffness (N/m), each row (k0, k1, k2, k3) of the energy per rest area
  //   k0 / 2 G_uu^2 + k1 G_uu G_vv + k2 / 2 G_vv^2 + k3 G_uv^2   (G the Green strain, u the warp),
  // at half the value ARCSim evaluates (it doubles them). Row 0 is at zero strain; rows 1 to 5 at a
  // largest principal stretch of 1 + 1/6 along 0, 22.5, 45, 67.5 and 90 degrees from the warp.
  std::array<std::array<double, 4>, 6> stretching;
  // ARCSim's hinge stiffness ke (N m) along 0, 45 and 90 degrees from the warp, at five curvatures
  // (its samples 0 to 4); its hinge energy is ke |e|^2 theta^2 / (8 (A0 + A1)).
  std::array<std::array<double, 5>, 3> bending;
};

// The specimens, in the data set's order.
const std::vector<MeasuredFabric>& measured_fabrics();
// nullptr when `name` is none of them.
const MeasuredFabric* find_fabric(std::string_view name);
// "name, name, ...": for error messages.
std::string fabric_names();

// The measured membrane model at Green strain G (2 x 2, in the warp/weft frame): the energy per
// rest area, with the stiffness interpolated as ARCSim does, linearly in the largest principal
// stretch from row 0 (at 1) to the direction's row (at 1 + 1/6, held beyond) and linearly between
// the two nearest directions of the principal axis (folded into [0, 90] degrees by the fabric's
// mirror symmetry), negative coefficients clamped to zero.
double measured_membrane_energy(const MeasuredFabric& f, const Eigen::Matrix2d& G);

struct FabricFit {
  ClothParams cloth;
  // The membrane fit's residual, |W_fit - W_measured| / |W_measured| over its sample states: how
  // much of the measured (anisotropic, stiffening) response one isotropic linear law misses.
  double membrane_residual = 0;
  // (largest - smallest) / mean of the 15 bending samples: how far the measured stiffness varies
  // with direction and curvature around the one value Taut keeps.
  double bending_spread = 0;
};

// Taut's linear cloth for a specimen:
// - density as measured;
// - stretch and shear: least squares of Taut's membrane energy, stretch / 2 (G_uu^2 + G_vv^2) +
//   shear G_uv^2, against the measured one over uniaxial stretches of 1 + m/48 (m = 1..8, up to
//   the data's 1 + 1/6) along nine directions (0 to 90 degrees in steps of 11.25) and simple
//   shears of m/48 along each axis;
// - bend: the flexural rigidity of ARCSim's hinge energy at the mean of the 15 samples. Summed over
//   a flat mesh bent to curvature k, |e|^2 theta^2 / (A0 + A1) gives k^2 per area, so ARCSim's
//   energy density is ke k^2 / 8 and its rigidity B = ke / 4.
FabricFit fit_fabric(const MeasuredFabric& f);

// The textile standard's bending length (B / (density g))^(1/3), m: the overhang at which a strip
// held level bends down to 41.5 degrees (Peirce 1930; ASTM D1388's cantilever test).
double bending_length(const ClothParams& c, double g = 9.81);

}  // namespace taut
