#include "deploy/launch/trainer.h"

#include <thread>

#include "actor/actor_service.h"
#include "common/bus/in_memory_bus.h"
#include "common/util/log.h"
#include "coordinator/coordinator.h"
#include "learner/learner_service.h"

namespace rgmt::deploy {

int ResolveNumActors(const config::RuntimeConfig& runtime) {
  return runtime.num_actors() > 0
             ? runtime.num_actors()
             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

Status TrainInProcess(const TrainOptions& options) {
  config::RunConfig cfg = options.config;
  const int num_actors = ResolveNumActors(cfg.runtime());
  cfg.mutable_runtime()->set_num_actors(num_actors);
  // One private in-memory domain per run: two runs in one process never meet.
  bus::InMemoryBusOptions bo;
  bo.run_id = cfg.run_id();
  bo.domain = bus::InMemoryBus::NewDomain();
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<bus::InMemoryBus> bus, bus::InMemoryBus::Create(bo));

  // Actors and the coordinator stop when the learner says STOP, or when this run ends.
  std::atomic<bool> done{false};
  learner::LearnerServiceOptions lo;
  lo.config = cfg;
  lo.run_dir = options.run_dir;
  lo.iterations = options.iterations;
  lo.from_checkpoint = options.from_checkpoint;
  lo.resume = options.resume;
  lo.inspect_update = options.inspect_update;
  lo.stop = options.stop;
  lo.progress = options.progress;
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<learner::LearnerService> learner,
                        learner::LearnerService::Create(lo, bus.get()));

  coordinator::CoordinatorOptions co;
  co.config = cfg;
  co.run_dir = options.run_dir;
  co.stop = &done;
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<coordinator::CoordinatorService> coordinator,
                        coordinator::CoordinatorService::Create(co, bus.get()));
  std::vector<std::unique_ptr<actor::ActorService>> actors;
  for (int a = 0; a < num_actors; ++a) {
    actor::ActorOptions ao;
    ao.config = cfg;
    ao.actor_id = a;
    ao.stop = &done;
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<actor::ActorService> actor,
                          actor::ActorService::Create(ao, bus.get()));
    actors.push_back(std::move(actor));
  }

  std::vector<Status> results(static_cast<size_t>(num_actors) + 1);
  std::vector<std::thread> threads;
  threads.emplace_back([&] { results[0] = coordinator->Run(); });
  for (int a = 0; a < num_actors; ++a) {
    threads.emplace_back([&, a] {
      results[a + 1] = actors[a]->Run();
      if (!results[a + 1].ok()) {
        RGMT_LOG(ERROR) << "actor " << a << ": " << results[a + 1].message();
      }
    });
  }
  const Status learned = learner->Run();
  done.store(true);
  for (std::thread& t : threads) t.join();
  RGMT_RETURN_IF_ERROR(learned);
  for (const Status& s : results) RGMT_RETURN_IF_ERROR(s);
  return OkStatus();
}

}  // namespace rgmt::deploy
