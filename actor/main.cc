// rgmt-actor: one actor process of a run (actor/actor_service.h).
#include "actor/actor_service.h"
#include "common/protocol/process.h"

int main(int argc, char** argv) {
  int64_t actor_id = 0;
  bool rejoin = false;
  rgmt::FlagParser flags(
      "rgmt-actor --config FILE --actor-id N [--set path=value]...",
      "One actor of a run: runtime.envs_per_actor MuJoCo environments in acquisition /\n"
      "consolidation roles, the learner's current policy, one trajectory chunk per horizon.\n"
      "Exits when the learner ends the run, or on SIGINT / SIGTERM.");
  flags.AddInt("actor-id", &actor_id,
               "this actor's id, unique in the run (>= 0): its envs' RNG streams");
  flags.AddBool(
      "rejoin", &rejoin,
      "restarted into a running run: no learner within runtime.timing.peer_lost_s is exit 5");
  return rgmt::protocol::ProcessMain("rgmt-actor", argc, argv, flags,
                                     [&](const rgmt::config::RunConfig& cfg, rgmt::bus::Bus* bus,
                                         const std::atomic<bool>* stop) -> rgmt::Status {
                                       rgmt::actor::ActorOptions o;
                                       o.config = cfg;
                                       o.actor_id = static_cast<int>(actor_id);
                                       o.stop = stop;
                                       o.rejoin = rejoin;
                                       RGMT_ASSIGN_OR_RETURN(
                                           auto actor, rgmt::actor::ActorService::Create(o, bus));
                                       return actor->Run();
                                     });
}
