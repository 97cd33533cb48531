// Detection metrics exactly as paper 000 §6.4 defines them: a defective element
// (missing, misplaced, wrong part) is a positive; a detection is an element the system
// calls nok. `uninspectable` counts as nok (the system did not vouch for the element)
// and is also counted on its own.
#pragma once

#include <string>

#include "cadinspect/util/json.h"

namespace cadinspect {

struct Confusion {
  int tp = 0;  // defective, called nok
  int fp = 0;  // conform, called nok
  int tn = 0;  // conform, called ok
  int fn = 0;  // defective, called ok
  int uninspectable = 0;  // of all the above, how many were uninspectable

  void Add(bool defective, bool called_nok, bool uninspectable_call);
  Confusion& operator+=(const Confusion& other);
  int total() const { return tp + fp + tn + fn; }
  double Accuracy() const;     // (TP + TN) / all
  double Sensitivity() const;  // TP / (TP + FN), = recall
  double Specificity() const;  // TN / (TN + FP)
  double Precision() const;    // TP / (TP + FP)
  double Recall() const { return Sensitivity(); }
  double FScore() const;       // 2 P R / (P + R)
  Json ToJson() const;
};

// The two counts of FORMATS.md's Scoring section, side by side: strict (uninspectable
// counts as nok, the paper's way) and decided (over the elements called ok or nok, the
// uninspectable ones counted apart with how many of them were defective).
struct Scores {
  Confusion strict;
  Confusion decided;
  int uninspectable = 0;            // elements left out of `decided`
  int uninspectable_defective = 0;  // of them, defective

  void Add(bool defective, bool called_nok, bool uninspectable_call);
  Scores& operator+=(const Scores& other);
  int total() const { return strict.total(); }
  double UninspectableShare() const { return total() > 0 ? static_cast<double>(uninspectable) / total() : 0.0; }
  Json ToJson() const;  // {"strict": {...}, "decided": {...}, "uninspectable": N, ...}
};

}  // namespace cadinspect
