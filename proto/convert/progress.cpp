#include "sigparam/wire/progress.h"

namespace sigparam::wire {

void toProto(Progress const& p, v1::Progress* out) {
  out->set_stage(p.stage);
  out->set_fraction(p.fraction);
  out->set_iteration(p.iteration);
  out->set_energy(p.energy);
  out->set_message(p.message);
  out->set_overall(p.overall);
}

Progress fromProto(v1::Progress const& p) {
  Progress out;
  out.stage = p.stage();
  out.fraction = p.fraction();
  out.iteration = p.iteration();
  out.energy = p.energy();
  out.message = p.message();
  out.overall = p.overall();
  return out;
}

}  // namespace sigparam::wire
