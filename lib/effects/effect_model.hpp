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
// instantiates each effect template once over a type-erased inner layer.
#include <ceres/jet.h>

#include <memory>
#include <string>
#include <vector>

#include "lib/fit/fit_problem.hpp"

namespace graincal::effects {

// The largest stack the run-time search builds (base 4 + effects): FitProblem needs a
// static parameter count; unused trailing parameters are held fixed at 0.
inline constexpr int kMaxParameters = 10;
using Jet = ceres::Jet<double, kMaxParameters>;

enum class RowKind { contact, free, shear };

struct HoldInterval {
  double start_s = 0, end_s = 0;  // a force-controlled hold, [start, end]
};

// A shear leg as the tangential layers see it (measured coordinates).
struct LegInfo {
  double origin_disp_m = 0;   // measured tangential displacement at the leg's start / reversal
  double origin_force_N = 0;  // measured tangential force there
  double normal_force_N = 0;  // mean normal force held over the leg
  int direction = 1;          // +1 the first leg's sense, −1 reversed
  bool virgin = true;         // first leg from rest; later legs follow Masing's rule
  double travel_m = 0;        // |end − origin| of the leg (slip-distance bookkeeping)
  bool origin_moving = true;  // the origin reading was taken with the sled moving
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
  double force_resolution_N = 0.02, disp_resolution_m = 0.01e-6;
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
};

// Type-erased layer: what the run-time search composes.
class Layer {
 public:
  virtual ~Layer() = default;
  virtual int parameter_count() const = 0;
  virtual double eval(const double* p, const Point<double>& q) const = 0;
  virtual Jet eval(const Jet* p, const Point<Jet>& q) const = 0;
};

// Lets an effect template wrap a type-erased inner layer.
struct ErasedLayer {
  std::shared_ptr<const Layer> layer;
  int parameter_count() const { return layer->parameter_count(); }
  double eval(const double* p, const Point<double>& q) const { return layer->eval(p, q); }
  Jet eval(const Jet* p, const Point<Jet>& q) const { return layer->eval(p, q); }
};

// Any static layer as a Layer (both scalar types).
template <class Model>
class LayerOf final : public Layer {
 public:
  explicit LayerOf(Model m) : model_(std::move(m)) {}
  int parameter_count() const override { return model_.parameter_count(); }
  double eval(const double* p, const Point<double>& q) const override { return model_.eval(p, q); }
  Jet eval(const Jet* p, const Point<Jet>& q) const override { return model_.eval(p, q); }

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

// Run-time stacks: Jet<double, kMaxParameters> exactly.
using ErasedModel = LayerModel<ErasedLayer, kMaxParameters>;

}  // namespace graincal::effects
