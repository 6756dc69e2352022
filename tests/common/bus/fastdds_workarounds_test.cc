#include "common/bus/fastdds_workarounds.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

#include "common/util/files.h"
#include "tests/testing/testing.h"

namespace rgmt::bus {
namespace {

constexpr uid_t kStranger = 4242;  // a uid with no files of its own here

// SHM_DIR/<name> owned by `uid` (the test runs as root, as CI does: chown needs it).
void Touch(const std::string& dir, const std::string& name, uid_t uid) {
  const std::string path = dir + "/" + name;
  ASSERT_TRUE(WriteFileAtomic(path, "x").ok()) << path;
  ASSERT_EQ(::chown(path.c_str(), uid, static_cast<gid_t>(-1)), 0) << path << " (run as root)";
}

std::string Port(int domain, int offset) { return std::to_string(DomainPortBase(domain) + offset); }

TEST(FastDdsWorkaroundsTest, ADomainWithAnotherUsersShmFilesIsNotTaken) {
  testing::TempDir shm;
  const uid_t me = ::getuid();
  ASSERT_NE(me, kStranger);
  Touch(shm.path(), "fastrtps_port" + Port(5, 10), kStranger);  // a participant's port
  Touch(shm.path(), "fastrtps_port" + Port(6, 0) + "_sl", me);  // mine: no obstacle
  Touch(shm.path(), "sem.fastrtps_port" + Port(7, 11) + "_mutex", kStranger);
  Touch(shm.path(), "fastrtps_port" + Port(8, 250), kStranger);  // domain 9's first port
  Touch(shm.path(), "fastrtps_5f3e2a", kStranger);               // a data segment: no port

  const std::optional<ShmOwner> five = ForeignShmOwner(5, shm.path(), me);
  ASSERT_TRUE(five.has_value());
  EXPECT_EQ(five->uid, kStranger);
  EXPECT_EQ(five->file, shm.path() + "/fastrtps_port" + Port(5, 10));
  EXPECT_FALSE(ForeignShmOwner(6, shm.path(), me).has_value());
  EXPECT_TRUE(ForeignShmOwner(7, shm.path(), me).has_value());
  EXPECT_FALSE(ForeignShmOwner(8, shm.path(), me).has_value());
  EXPECT_TRUE(ForeignShmOwner(9, shm.path(), me).has_value());
  // The stranger sees mine the same way.
  EXPECT_TRUE(ForeignShmOwner(6, shm.path(), kStranger).has_value());

  EXPECT_EQ(DomainOfThisUser(5, shm.path(), me), 6);
  EXPECT_EQ(DomainOfThisUser(7, shm.path(), me), 8);
  EXPECT_EQ(DomainOfThisUser(9, shm.path(), me), 10);
  EXPECT_EQ(DomainOfThisUser(4, shm.path(), me), 4);
  Touch(shm.path(), "fastrtps_port" + Port(99, 10), kStranger);
  EXPECT_EQ(DomainOfThisUser(99, shm.path(), me), 1);  // wraps within 1..99
}

}  // namespace
}  // namespace rgmt::bus
