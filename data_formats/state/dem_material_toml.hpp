#pragma once
// Minimal DEM material parameters read from TOML, for `graincal dem prepare --params`.
// The full parameter-file schema (provenance, ranges, per-law blocks) is a later issue
// in data_formats/params/; this reader takes only the five keys the sample needs, at the
// top level or under a [dem] / [material] table, and is meant to be replaced by it.
//   E_Pa = 5.0e10          poisson = 0.12        density_kg_m3 = 2650.0
//   mu = 0.23              mu_prep = 0.0
// Unknown keys are left for the later schema (not an error); wrong types and values
// outside their physical range are errors naming file, line and column.
#include <optional>
#include <string>

namespace graincal::formats {

struct DemMaterialParams {
  std::optional<double> E_Pa, poisson, density_kg_m3, mu, mu_prep;
};

DemMaterialParams read_dem_material_toml(const std::string& path);
DemMaterialParams parse_dem_material_toml(const std::string& text, const std::string& source_name);

}  // namespace graincal::formats
