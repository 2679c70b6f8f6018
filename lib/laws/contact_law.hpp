#pragma once
// The run-time face of a contact law, for the registry and the tools: a name, a kind,
// its parameter descriptors and values, and its force / tangent stiffness along its
// loading curve. The fits and the DEM core call the templated kernels directly; this
// interface is for choosing a law by name and evaluating it with double.
#include <memory>
#include <string>
#include <vector>

#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/parameter.hpp"

namespace graincal::laws {

enum class LawKind { normal, tangential };
inline const char* to_string(LawKind k) { return k == LawKind::normal ? "normal" : "tangential"; }

// What a law needs beside its own parameters: the grain pair, and for tangential laws
// the normal force held during shearing.
struct LawContext {
  ContactGeometry geometry{1e-3, 1e-3, 0.12};
  double normal_force_N = 0.0;
};

class ContactLaw {
 public:
  virtual ~ContactLaw() = default;
  virtual const char* name() const = 0;
  virtual LawKind kind() const = 0;
  virtual const std::vector<ParameterDescriptor>& parameters() const = 0;
  virtual ParameterValues values() const = 0;
  // normal laws: force at normal displacement x (m) from the contact point;
  // tangential laws: force on the virgin curve at tangential displacement x (m).
  virtual double force(double x) const = 0;
  // dF/dx at x (the TANGENT stiffness, N/m).
  virtual double tangent_stiffness(double x) const = 0;
};

}  // namespace graincal::laws
