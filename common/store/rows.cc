#include "common/store/rows.h"

#include <string>

namespace rgmt::store {

const char* ClipSetName(ClipSet set) {
  switch (set) {
    case ClipSet::kUnassigned:
      return "unassigned";
    case ClipSet::kMastered:
      return "mastered";
    case ClipSet::kChallenging:
      return "challenging";
  }
  return "unknown";
}

StatusOr<ClipSet> ParseClipSet(std::string_view name) {
  for (ClipSet set : {ClipSet::kUnassigned, ClipSet::kMastered, ClipSet::kChallenging}) {
    if (name == ClipSetName(set)) return set;
  }
  return InvalidArgumentError("clip set '" + std::string(name) +
                              "' must be unassigned, mastered or challenging");
}

const char* ActorStateName(ActorState state) {
  switch (state) {
    case ActorState::kAlive:
      return "alive";
    case ActorState::kLost:
      return "lost";
    case ActorState::kStopped:
      return "stopped";
  }
  return "unknown";
}

StatusOr<ActorState> ParseActorState(std::string_view name) {
  for (ActorState state : {ActorState::kAlive, ActorState::kLost, ActorState::kStopped}) {
    if (name == ActorStateName(state)) return state;
  }
  return InvalidArgumentError("actor state '" + std::string(name) +
                              "' must be alive, lost or stopped");
}

}  // namespace rgmt::store
