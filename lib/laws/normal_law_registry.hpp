#pragma once
// The normal contact laws, one row each. Everything that chooses a normal law by name — the
// parameter file's [normal] law, the DEM settings, the state files, the stiffness at a force,
// export — resolves it here, by the row's name, and reads the row's parameter specs.
// A row is a struct with the members lib/laws/normal_law.hpp lists; adding a law is its
// header and one entry in NormalLawRows below (docs/how-to-add-a-law.md).
#include <array>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>

#include "lib/laws/hertz_law.hpp"
#include "lib/laws/linear_hertz.hpp"
#include "lib/laws/material_parameters.hpp"
#include "lib/laws/normal_law.hpp"
#include "lib/laws/rough_hertz.hpp"

namespace graincal::laws {

template <class... Rows>
struct NormalLawList {
  static constexpr std::size_t size = sizeof...(Rows);
};

// ---- the rows ---------------------------------------------------------------------------
using NormalLawRows = NormalLawList<HertzNormalLaw, RoughHertzLaw, LinearHertzLaw>;
// -----------------------------------------------------------------------------------------

// A row's own parameters (beside E), in the order of its specs.
inline constexpr std::size_t kMaxNormalLawParameters = 4;
using NormalLawParameters = std::array<double, kMaxNormalLawParameters>;

// The run-time view of a row.
struct NormalLawRow {
  std::string_view name, formula;
  std::span<const ParameterSpec> parameters;
  std::span<const EngineExpression> engines;
  bool vectorizable;
  const EngineExpression* engine(std::string_view engine) const {
    for (const auto& e : engines)
      if (e.engine == engine) return &e;
    return nullptr;
  }
  // The row's parameter defaults, in spec order.
  NormalLawParameters defaults() const {
    NormalLawParameters p{};
    for (std::size_t k = 0; k < parameters.size(); ++k) p[k] = parameters[k].default_value;
    return p;
  }
};

namespace detail {
template <class... Rows>
constexpr std::array<NormalLawRow, sizeof...(Rows)> rows_of(NormalLawList<Rows...>) {
  static_assert(((Rows::parameters.size() <= kMaxNormalLawParameters) && ...), "raise kMaxNormalLawParameters");
  return {NormalLawRow{Rows::name, Rows::formula, Rows::parameters, Rows::engines, Rows::vectorizable}...};
}
template <class... Rows, class F, std::size_t... I>
decltype(auto) dispatch(NormalLawList<Rows...>, std::size_t index, const double* p, F&& f,
                        std::index_sequence<I...>) {
  using First = std::tuple_element_t<0, std::tuple<Rows...>>;
  using Result = decltype(f(First::from(p)));
  if constexpr (std::is_void_v<Result>) {
    (void)((index == I ? (f(Rows::from(p)), true) : false) || ...);
  } else {
    Result out{};
    (void)((index == I ? (out = f(Rows::from(p)), true) : false) || ...);
    return out;
  }
}
}  // namespace detail

inline constexpr std::array<NormalLawRow, NormalLawRows::size> kNormalLawRows = detail::rows_of(NormalLawRows{});

inline std::span<const NormalLawRow> normal_law_rows() { return kNormalLawRows; }

// "hertz | rough_hertz | linear_hertz", for messages.
inline std::string normal_law_names(std::string_view separator = " | ") {
  std::string s;
  for (const auto& r : kNormalLawRows) s += (s.empty() ? "" : std::string(separator)) + std::string(r.name);
  return s;
}

// The row index of `name`; throws std::invalid_argument listing the known laws otherwise.
inline std::size_t normal_law_index(std::string_view name) {
  for (std::size_t k = 0; k < kNormalLawRows.size(); ++k)
    if (kNormalLawRows[k].name == name) return k;
  throw std::invalid_argument("normal law '" + std::string(name) + "' is not known (" + normal_law_names() + ")");
}

template <class Row>
constexpr std::size_t normal_law_index_of() {
  for (std::size_t k = 0; k < kNormalLawRows.size(); ++k)
    if (kNormalLawRows[k].name == Row::name) return k;
  return kNormalLawRows.size();
}

inline const NormalLawRow& normal_law_row(std::size_t index) {
  if (index >= kNormalLawRows.size())
    throw std::invalid_argument("normal law row " + std::to_string(index) + " does not exist (" + normal_law_names() +
                                ")");
  return kNormalLawRows[index];
}

// Calls f(row policy built from p) for the row `index`: the run-time → compile-time switch of
// the DEM force loop and of every cold-path evaluation.
template <class F>
decltype(auto) with_normal_law_row(std::size_t index, const NormalLawParameters& p, F&& f) {
  normal_law_row(index);  // throws on a bad index
  return detail::dispatch(NormalLawRows{}, index, p.data(), std::forward<F>(f),
                          std::make_index_sequence<NormalLawRows::size>{});
}

// Throws std::invalid_argument "<where>: <law> parameter <name> = v unit is outside ..." for
// the first of the row's parameters outside its spec.
inline void validate_normal_law_parameters(std::size_t index, const NormalLawParameters& p, std::string_view where) {
  const NormalLawRow& row = normal_law_row(index);
  for (std::size_t k = 0; k < row.parameters.size(); ++k)
    if (!row.parameters[k].admits(p[k]))
      throw std::invalid_argument(std::string(where) + ": " + std::string(row.name) + " parameter " +
                                  row.parameters[k].out_of_range(p[k]));
}

}  // namespace graincal::laws
