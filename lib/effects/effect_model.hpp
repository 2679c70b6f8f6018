#pragma once
// The seam between a base contact law and the apparatus effects that diagnosis stacks on
// it. A log becomes a table of Rows (one per data point the diagnosis uses, whole log:
// approach, loading, holds, unloading, shear legs), each a Sample of FitProblem whose
// Sample.group indexes its Row. A model layer evaluates, for one Row, the reading it
// predicts from a Point<T> — the independent variable as the layer below should see it.
//
//   normal tests:      contact rows  y = measured displacement (m), x = measured force (N)
//                      free rows     y = measured force (N) while the grains do not touch
//   tangential tests:  shear rows    y = measured tangential force (N), x = measured
//                      tangential displacement (m)
//
// A layer is a small functor `template <class Inner> struct Effect` (Ceres style) with
//   int parameter_count() const;                       inner's + its own
//   template <class T> T eval(const T* p, const Point<T>& q) const;
// It may change q before handing it in (force_offset: F → F − F_b) and/or add to what
// the inner layer returns (normal_compliance: δ += C·F). Own parameters sit after the
// inner ones. Static stacks (Compliance<Drift<HertzBase>>) work with FitProblem through
// LayerModel; the diagnosis search composes at run time through ErasedLayer, which
// instantiates each effect template over a type-erased inner layer, for double and for
// every Jet width 1..kMaxParameters (lib/diagnosis/stack_fit.hpp fits with the width of
// the stack).
#include <ceres/jet.h>

#include <memory>
#include <string>
#include <vector>

#include "lib/fit/fit_problem.hpp"

namespace graincal::effects {

// The largest stack the run-time search builds (base 4 + effects). The run-time layers
// evaluate Jets of exactly the stack's parameter count (JetN<N>, N = 1..kMaxParameters):
// a residual of a 5-parameter stack carries 5 derivative lanes, not kMaxParameters.
inline constexpr int kMaxParameters = 10;
template <int N>
using JetN = ceres::Jet<double, N>;
using Jet = JetN<kMaxParameters>;

enum class RowKind { contact, free, shear };

struct HoldInterval {
  double start_s = 0, end_s = 0;  // a force-controlled hold, [start, end]
};

// A shear leg as the tangential layers see it (measured coordinates).
struct LegInfo {
  double origin_disp_m = 0;   // measured tangential displacement at the leg's start / reversal
  double origin_force_N = 0;  // measured tangential force there
  double normal_force_N = 0;  // mean normal force held over the leg
  double normal_force_stderr_N = 0;  // its standard error (k_t0's interval carries it)
  int direction = 1;          // +1 the first leg's sense, −1 reversed
  bool virgin = true;         // first leg from rest; later legs follow Masing's rule
  double travel_m = 0;        // |end − origin| of the leg (slip-distance bookkeeping)
  double end_force_N = 0;     // measured force at the leg's end (mean of its last rows):
                              // the frame's share C·|end − origin force| of travel_m is not slip
  bool origin_moving = true;  // the origin reading was taken with the sled moving
  // A first leg whose record starts with the sled already moving: no reading shows where
  // the contact left rest, so that displacement is a parameter of the base law
  // (first_leg_origin_m, lib/effects/tangential_base.hpp) and origin_disp_m is only its
  // starting value; the contact force there is origin_force_N = 0.
  bool origin_fitted = false;
  double end_disp_m = 0;  // measured displacement at the leg's last row (travel from a fitted origin)
};

struct Row {
  RowKind kind = RowKind::contact;
  double t = 0;          // time (s)
  double x = 0;          // measured independent variable (force N, or tangential disp m)
  double y = 0;          // measured observable
  double carried = 0;    // normal: the largest measured force up to this row (N)
  int leg = -1;          // tangential: index into Data::legs
  std::size_t log_row = 0;
};

// What every layer may look up: rows, holds, legs.
struct Data {
  std::vector<Row> rows;
  std::vector<HoldInterval> holds;
  std::vector<LegInfo> legs;
  double max_force_N = 0;       // largest |force| of the log (for plausibility, %-errors)
  double duration_s = 0;
  double force_sigma_N = 0, disp_sigma_m = 0;
  // Sensor steps (0: continuous readings); the effects' units (lib/effects/effect_scales.hpp).
  double force_resolution_N = 0, disp_resolution_m = 0;
};

// The point a layer evaluates at.
template <class T>
struct Point {
  T x;        // force (normal) or tangential displacement, as this layer should see it
  T carried;  // normal: largest force carried so far, same shift as x
  T origin_force_shift;  // tangential: subtract from a leg's measured origin force to get
                         // the contact's (sled friction, baseline)
  T origin_disp_shift;   // tangential: subtract from a leg's measured origin displacement
                         // (compliance C·T at the origin)
  const Row* row;
  const Data* data;
  T origin_force_scale = T(1);  // tangential: multiplies the contact's origin force (slip
                                // hardening: T = μ(s)·N·τ, the reversal's τ_r = T_r/(μ_r N) is kept)
  T series_compliance = T(0);   // tangential: compliance in series above this layer (m/N);
                                // x is already the contact's, leg travels are still measured
};

// Type-erased layer: what the run-time search composes. One virtual eval per Jet width
// (GRAINCAL_FOR_EACH_JET_WIDTH), so a fit differentiates in as many lanes as it has
// parameters.
#define GRAINCAL_FOR_EACH_JET_WIDTH(X) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10)
static_assert(kMaxParameters == 10, "GRAINCAL_FOR_EACH_JET_WIDTH lists widths 1..kMaxParameters");

class Layer {
 public:
  virtual ~Layer() = default;
  virtual int parameter_count() const = 0;
  virtual double eval(const double* p, const Point<double>& q) const = 0;
#define GRAINCAL_LAYER_EVAL(N) virtual JetN<N> eval(const JetN<N>* p, const Point<JetN<N>>& q) const = 0;
  GRAINCAL_FOR_EACH_JET_WIDTH(GRAINCAL_LAYER_EVAL)
#undef GRAINCAL_LAYER_EVAL
};

// Lets an effect template wrap a type-erased inner layer.
struct ErasedLayer {
  std::shared_ptr<const Layer> layer;
  int parameter_count() const { return layer->parameter_count(); }
  template <class T>
  T eval(const T* p, const Point<T>& q) const { return layer->eval(p, q); }
};

// Any static layer as a Layer (every scalar type).
template <class Model>
class LayerOf final : public Layer {
 public:
  explicit LayerOf(Model m) : model_(std::move(m)) {}
  int parameter_count() const override { return model_.parameter_count(); }
  double eval(const double* p, const Point<double>& q) const override { return model_.eval(p, q); }
#define GRAINCAL_LAYER_OF_EVAL(N) \
  JetN<N> eval(const JetN<N>* p, const Point<JetN<N>>& q) const override { return model_.eval(p, q); }
  GRAINCAL_FOR_EACH_JET_WIDTH(GRAINCAL_LAYER_OF_EVAL)
#undef GRAINCAL_LAYER_OF_EVAL

 private:
  Model model_;
};

template <class Model>
std::shared_ptr<const Layer> erase(Model m) {
  return std::make_shared<LayerOf<Model>>(std::move(m));
}

// A layer stack as a FitProblem Model: Sample.group is the Row index.
template <class Top, int P>
struct LayerModel {
  static constexpr int kParameters = P;
  Top top;
  std::shared_ptr<const Data> data;
  template <class T>
  T operator()(const T* p, const fit::Sample& s) const {
    const Row& r = data->rows[static_cast<std::size_t>(s.group)];
    const Point<T> q{T(r.x), T(r.carried), T(0), T(0), &r, data.get()};
    return top.eval(p, q);
  }
};

// A run-time stack of P parameters as a FitProblem Model (Jets of width P).
template <int P>
using ErasedModel = LayerModel<ErasedLayer, P>;

}  // namespace graincal::effects
