#pragma once
// The supervisor (stage 3 of a tick): two orthogonal regions, Locomotion {Stand, Walk} and
// Manipulation {Idle, Approach, Grasp, Lift, Hold, Release, Place}, each a state machine whose
// transitions are data: (from, guard, to, name) rows, tried in order; the first row leaving the
// current state whose guard holds fires. A guard is a plain function of the tick's context, so a
// step allocates nothing. Header-only: the context type is the controller's (or a test's).
#include <array>
#include <vector>

namespace dshumanoid {

enum class Locomotion : int { Stand = 0, Walk };
enum class Manipulation : int { Idle = 0, Approach, Grasp, Lift, Hold, Release, Place };  // Place: set down, then Release
inline const char* to_string(Locomotion mode) {
  switch (mode) {
    case Locomotion::Stand: return "stand";
    case Locomotion::Walk: return "walk";
  }
  return "unknown";
}
inline const char* to_string(Manipulation mode) {
  switch (mode) {
    case Manipulation::Idle: return "idle";
    case Manipulation::Approach: return "approach";
    case Manipulation::Grasp: return "grasp";
    case Manipulation::Lift: return "lift";
    case Manipulation::Hold: return "hold";
    case Manipulation::Release: return "release";
    case Manipulation::Place: return "place";
  }
  return "unknown";
}

enum Region : int { kLocomotion = 0, kManipulation = 1 };

template <class Context>
struct Transition {
  int from;
  bool (*guard)(const Context&);
  int to;
  const char* name;  // why, for logs ("object reachable", "held too long", ...)
};

template <class Context>
class Supervisor {
 public:
  using Table = std::vector<Transition<Context>>;
  /// One transition table per region and the initial states.
  Supervisor(std::array<Table, 2> tables, std::array<int, 2> initial) : tables_(std::move(tables)), initial_(initial) {
    reset(0.0);
  }
  void reset(double t) {
    state_ = initial_;
    entered_ = {t, t};
    fired_ = {nullptr, nullptr};
  }
  /// Evaluates each region once at time t [s]; returns a bit per region that changed state
  /// (bit r = region r). `on_change(region, from, to)` runs for each change (exit / enter hooks).
  template <class OnChange>
  int step(const Context& context, double t, OnChange&& on_change) {
    int changed = 0;
    for (int r = 0; r < 2; ++r) {
      for (const Transition<Context>& row : tables_[r]) {
        if (row.from != state_[r] || !row.guard(context)) continue;
        const int from = state_[r];
        state_[r] = row.to;
        entered_[r] = t;
        fired_[r] = row.name;
        changed |= 1 << r;
        on_change(r, from, row.to);
        break;  // one transition per region and tick
      }
    }
    return changed;
  }
  int state(int region) const { return state_[region]; }
  double entered(int region) const { return entered_[region]; }  // [s]
  const char* last_transition(int region) const { return fired_[region]; }  // nullptr before the first
  /// Forces a region into a state (e.g. a user's request); counts as entered at t.
  void set(int region, int state, double t) {
    state_[region] = state;
    entered_[region] = t;
  }
  const Table& table(int region) const { return tables_[region]; }

 private:
  std::array<Table, 2> tables_;
  std::array<int, 2> initial_;
  std::array<int, 2> state_{0, 0};
  std::array<double, 2> entered_{0.0, 0.0};
  std::array<const char*, 2> fired_{nullptr, nullptr};
};

}  // namespace dshumanoid
