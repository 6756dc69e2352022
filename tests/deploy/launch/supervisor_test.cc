#include "deploy/launch/supervisor.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>

#include "common/util/files.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

ChildSpec Shell(const std::string& name, ChildRole role, const std::string& script,
                const std::string& log) {
  ChildSpec spec;
  spec.name = name;
  spec.role = role;
  spec.path = "/bin/sh";
  spec.args = {"-c", script};
  spec.log_path = log;
  return spec;
}

// Runs the supervision loop (reap, restart what the policy allows, start what is due) until
// nothing runs or is pending, or 20 s pass; returns the number of restarts scheduled.
int Supervise(Supervisor& s) {
  int scheduled = 0;
  const double deadline = SteadySeconds() + 20;
  while ((s.AnyRunning() || s.AnyPendingRestart()) && SteadySeconds() < deadline) {
    for (Child* c : s.Reap()) {
      if (!ExitedCleanly(c->status)) scheduled += s.ScheduleRestart(*c);
    }
    s.StartDueRestarts(nullptr);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return scheduled;
}

TEST(RestartPolicyTest, DelaysDoubleUpToTheCapAndFinalCodesAreNotRetried) {
  RestartPolicy p;
  p.backoff_s = 0.5;
  p.max_delay_s = 3;
  EXPECT_DOUBLE_EQ(p.Delay(0), 0.5);
  EXPECT_DOUBLE_EQ(p.Delay(1), 1.0);
  EXPECT_DOUBLE_EQ(p.Delay(2), 2.0);
  EXPECT_DOUBLE_EQ(p.Delay(3), 3.0);
  EXPECT_DOUBLE_EQ(p.Delay(10), 3.0);
  // waitpid statuses: exit 2, 3, 4 are final; exit 1 and a signal are not.
  EXPECT_TRUE(p.IsFinal(2 << 8));
  EXPECT_TRUE(p.IsFinal(3 << 8));
  EXPECT_TRUE(p.IsFinal(4 << 8));
  EXPECT_FALSE(p.IsFinal(1 << 8));
  EXPECT_FALSE(p.IsFinal(SIGKILL));
}

TEST(SupervisorTest, ADeadChildIsRestartedWithItsRestartArgumentsUpToMaxRestarts) {
  testing::TempDir dir;
  const std::string log = dir.path() + "/child.log";
  RestartPolicy p;
  p.max_restarts = 2;
  p.backoff_s = 0.01;
  Supervisor s(p);
  ChildSpec spec = Shell("worker", ChildRole::kActor, "echo first; exit 1", log);
  spec.restart_args = {"-c", "echo again; exit 1"};
  ASSERT_TRUE(s.Start(spec).ok());
  EXPECT_EQ(Supervise(s), 2);
  ASSERT_EQ(s.children().size(), 1u);
  EXPECT_EQ(s.children()[0].restarts, 2);
  EXPECT_EQ(DescribeStatus(s.children()[0].status), "exit 1");
  StatusOr<std::string> text = ReadFile(log);
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(*text, "first\nagain\nagain\n");
  EXPECT_EQ(TailOfFile(log, 1), "again\n");
}

TEST(SupervisorTest, AFinalExitCodeIsNotRestarted) {
  testing::TempDir dir;
  RestartPolicy p;
  p.max_restarts = 5;
  p.backoff_s = 0.01;
  Supervisor s(p);
  ASSERT_TRUE(s.Start(Shell("learner", ChildRole::kLearner, "exit 3", dir.path() + "/l.log")).ok());
  EXPECT_EQ(Supervise(s), 0);
  EXPECT_EQ(s.children()[0].restarts, 0);
  EXPECT_EQ(ExitCodeOf(s.children()[0].status), 3);
}

TEST(SupervisorTest, SignalsReachOneRoleAndWaitAllEndsTheRest) {
  testing::TempDir dir;
  Supervisor s(RestartPolicy{});
  ASSERT_TRUE(
      s.Start(Shell("learner", ChildRole::kLearner, "exec sleep 30", dir.path() + "/l.log")).ok());
  ASSERT_TRUE(
      s.Start(Shell("actor 0", ChildRole::kActor, "exec sleep 30", dir.path() + "/a.log")).ok());
  EXPECT_TRUE(s.Running(ChildRole::kLearner));
  EXPECT_TRUE(s.Running(ChildRole::kActor));
  EXPECT_FALSE(s.Running(ChildRole::kCoordinator));
  // One process group, led by the first child.
  EXPECT_EQ(::getpgid(s.children()[0].pid), s.children()[0].pid);
  EXPECT_EQ(::getpgid(s.children()[1].pid), s.children()[0].pid);
  s.Signal(SIGTERM, ChildRole::kActor);
  std::vector<Child*> exited;
  const double deadline = SteadySeconds() + 10;
  while (exited.empty() && SteadySeconds() < deadline) {
    exited = s.Reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(exited.size(), 1u);
  EXPECT_EQ(exited[0]->spec.name, "actor 0");
  EXPECT_EQ(DescribeStatus(exited[0]->status), std::string("killed by ") + strsignal(SIGTERM));
  EXPECT_TRUE(s.Running(ChildRole::kLearner));
  // The learner ignores nothing: the grace period ends with SIGKILL at the latest.
  s.Signal(SIGTERM, ChildRole::kLearner);
  s.WaitAll(10, SIGKILL);
  EXPECT_FALSE(s.AnyRunning());
}

TEST(SupervisorTest, AChildThatCannotBeStartedIsAnError) {
  Supervisor s(RestartPolicy{});
  Status st = s.Start(Shell("x", ChildRole::kActor, "true", "/nonexistent-dir/x.log"));
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("/nonexistent-dir/x.log"), std::string::npos) << st.message();
  EXPECT_TRUE(s.children().empty());
}

}  // namespace
}  // namespace rgmt::deploy
