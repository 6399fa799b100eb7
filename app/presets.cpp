#include "app/presets.hpp"

#include <cstdio>
#include <nlohmann/json.hpp>

#include "engine/step/fabrics.hpp"

namespace taut {

int presets_command(bool json) {
  nlohmann::json out = nlohmann::json::array();
  if (!json) {
    std::printf(
        "| preset | specimen | density kg/m^2 | stretch N/m | shear N/m | bend N m | bending length cm | membrane "
        "fit residual | bending spread |\n|---|---|---|---|---|---|---|---|---|\n");
  }
  for (const MeasuredFabric& f : measured_fabrics()) {
    const FabricFit fit = fit_fabric(f);
    const double c = bending_length(fit.cloth);
    if (json) {
      out.push_back({{"name", f.name},
                     {"garment", f.garment},
                     {"fibre", f.fibre},
                     {"density", fit.cloth.density},
                     {"stretch", fit.cloth.stretch},
                     {"shear", fit.cloth.shear},
                     {"bend", fit.cloth.bend},
                     {"bending_length", c},
                     {"membrane_residual", fit.membrane_residual},
                     {"bending_spread", fit.bending_spread}});
    } else {
      std::printf("| %s | %s, %s | %.3f | %.0f | %.1f | %.3g | %.2f | %.2f | %.2f |\n", f.name.c_str(),
                  f.garment.c_str(), f.fibre.c_str(), fit.cloth.density, fit.cloth.stretch, fit.cloth.shear,
                  fit.cloth.bend, 100 * c, fit.membrane_residual, fit.bending_spread);
    }
  }
  if (json) std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace taut
