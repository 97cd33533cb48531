#include "cadinspect/eval/metrics.h"

namespace cadinspect {
namespace {

// A ratio whose denominator is 0 is reported as 1 when its numerator is 0 too (nothing
// to get wrong), following the convention that an empty class is not a failure.
double Ratio(int numerator, int denominator) {
  return denominator == 0 ? 1.0 : static_cast<double>(numerator) / denominator;
}

}  // namespace

void Confusion::Add(bool defective, bool called_nok, bool uninspectable_call) {
  if (defective) (called_nok ? tp : fn)++;
  else (called_nok ? fp : tn)++;
  if (uninspectable_call) ++uninspectable;
}

Confusion& Confusion::operator+=(const Confusion& o) {
  tp += o.tp;
  fp += o.fp;
  tn += o.tn;
  fn += o.fn;
  uninspectable += o.uninspectable;
  return *this;
}

double Confusion::Accuracy() const { return Ratio(tp + tn, total()); }
double Confusion::Sensitivity() const { return Ratio(tp, tp + fn); }
double Confusion::Specificity() const { return Ratio(tn, tn + fp); }
double Confusion::Precision() const { return Ratio(tp, tp + fp); }
double Confusion::FScore() const {
  const double p = Precision(), r = Recall();
  return p + r > 0 ? 2 * p * r / (p + r) : 0.0;
}

Json Confusion::ToJson() const {
  return {{"tp", tp}, {"fp", fp}, {"tn", tn}, {"fn", fn}, {"elements", total()}, {"uninspectable", uninspectable},
          {"accuracy", Accuracy()}, {"sensitivity", Sensitivity()}, {"specificity", Specificity()},
          {"precision", Precision()}, {"recall", Recall()}, {"f_score", FScore()}};
}

void Scores::Add(bool defective, bool called_nok, bool uninspectable_call) {
  strict.Add(defective, called_nok || uninspectable_call, uninspectable_call);
  if (uninspectable_call) {
    ++uninspectable;
    uninspectable_defective += defective;
  } else {
    decided.Add(defective, called_nok, false);
  }
}

Scores& Scores::operator+=(const Scores& o) {
  strict += o.strict;
  decided += o.decided;
  uninspectable += o.uninspectable;
  uninspectable_defective += o.uninspectable_defective;
  return *this;
}

Json Scores::ToJson() const {
  return {{"strict", strict.ToJson()},
          {"decided", decided.ToJson()},
          {"uninspectable", uninspectable},
          {"uninspectable_share", UninspectableShare()},
          {"uninspectable_defective", uninspectable_defective}};
}

}  // namespace cadinspect
