#include "common/bus/fastdds_workarounds.h"

#include <dirent.h>
#include <fastrtps/attributes/LibrarySettingsAttributes.h>
#include <fastrtps/utils/IPFinder.h>
#include <fastrtps/utils/md5.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fcntl.h>
#include <pwd.h>
#include <sys/file.h>
#include <sys/stat.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <mutex>
#include <set>
#include <thread>

namespace rgmt::bus {

namespace rtps = eprosima::fastrtps::rtps;

namespace {
std::mutex g_unusable_mu;
std::set<int>& UnusableIds() {
  static std::set<int> ids;
  return ids;
}
}  // namespace

void MarkShmParticipantIdUnusable(int id) {
  if (id < 0) return;
  std::lock_guard<std::mutex> lock(g_unusable_mu);
  UnusableIds().insert(id);
}

int DomainPortBase(int domain_id) { return 7400 + 250 * domain_id; }

std::string ShmDiscoveryLockPath(int domain_id, const std::string& shm_dir) {
  return shm_dir + "/fastrtps_port" + std::to_string(DomainPortBase(domain_id)) + "_sl";
}

StatusOr<std::unique_ptr<ShmDiscoveryLock>> ShmDiscoveryLock::Acquire(int domain_id,
                                                                      const std::string& shm_dir) {
  std::string path = ShmDiscoveryLockPath(domain_id, shm_dir);
  std::string last_error;
  // An exclusive holder (Fast DDS's zombie test, a last participant removing the file) holds
  // it for a moment; the file may be unlinked between our open and our lock: then again.
  for (int attempt = 0; attempt < 100; ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    // The mode Fast DDS creates it with: any user's participant may lock it.
    const int fd = ::open(path.c_str(), O_RDONLY | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) return UnavailableError(path + ": " + std::strerror(errno));
    if (::flock(fd, LOCK_SH | LOCK_NB) != 0) {
      last_error = std::string("shared lock: ") + std::strerror(errno);
      ::close(fd);
      continue;
    }
    struct stat held, named;
    if (::fstat(fd, &held) == 0 && ::stat(path.c_str(), &named) == 0 &&
        held.st_ino == named.st_ino && held.st_dev == named.st_dev) {
      return std::unique_ptr<ShmDiscoveryLock>(new ShmDiscoveryLock(fd, std::move(path)));
    }
    last_error = "the file was replaced while it was being locked";
    ::close(fd);
  }
  return UnavailableError(path + ": " + last_error + " (2 s of tries)");
}

ShmDiscoveryLock::~ShmDiscoveryLock() {
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
  const int fd = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  if (::flock(fd, LOCK_EX | LOCK_NB) == 0) ::unlink(path_.c_str());
  ::close(fd);
}

int FreshShmParticipantId(int domain_id, const std::string& shm_dir) {
  for (int id = 0; id < kMaxShmParticipantIds; ++id) {
    const int meta = DomainPortBase(domain_id) + 10 + 2 * id;
    bool used = false;
    {
      std::lock_guard<std::mutex> lock(g_unusable_mu);
      used = UnusableIds().count(id) > 0;
    }
    for (int port : {meta, meta + 1}) {
      struct stat st;
      used = used || ::stat((shm_dir + "/fastrtps_port" + std::to_string(port)).c_str(), &st) == 0;
    }
    if (!used) return id;
  }
  return -1;
}

// Fast DDS's host id, as its SHM locators carry it (bytes 1-2 of the address; Fast DDS 2.9.1
// src/cpp/utils/Host.hpp, not installed): the MD5 of this host's IPv4 addresses folded into
// 16 bits, or 127.1 with none. An SHM locator of another host id is not sent to.
uint16_t FastDdsHostId() {
  static const uint16_t id = [] {
    eprosima::fastdds::rtps::LocatorList addresses;
    rtps::IPFinder::getIP4Address(&addresses);
    uint16_t v = 0;
    if (addresses.size() == 0) {
      reinterpret_cast<uint8_t*>(&v)[0] = 127;
      reinterpret_cast<uint8_t*>(&v)[1] = 1;
      return v;
    }
    ::MD5 md5;
    for (const auto& l : addresses) md5.update(l.address, sizeof(l.address));
    md5.finalize();
    for (size_t i = 0; i < sizeof(md5.digest); i += 2) {
      v ^= static_cast<uint16_t>((static_cast<uint16_t>(md5.digest[i]) << 8) | md5.digest[i + 1]);
    }
    return v;
  }();
  return id;
}

// The metatraffic (discovery) unicast ports that a live participant of this host listens on
// in the domain, but `own_id`'s: those whose listener lock "fastrtps_port<N>_el" in `shm_dir`
// is held (Fast DDS holds it, flock'ed, while the listener lives). A dead participant's port
// is left out: opening it would make Fast DDS replace it ("Zombie. Reset the port") under
// survivors that still write to the old one.
std::vector<uint32_t> ShmMetatrafficPeers(int domain_id, int own_id, const std::string& shm_dir) {
  std::vector<uint32_t> ports;
  for (int id = 0; id < kMaxShmParticipantIds; ++id) {
    if (id == own_id) continue;
    const int meta = DomainPortBase(domain_id) + 10 + 2 * id;
    const std::string lock = shm_dir + "/fastrtps_port" + std::to_string(meta) + "_el";
    const int fd = ::open(lock.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) continue;
    const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
    ::close(fd);  // releases the lock if it was free (a dead listener's)
    if (held) ports.push_back(static_cast<uint32_t>(meta));
  }
  return ports;
}

std::optional<ShmOwner> ForeignShmOwner(int domain_id, const std::string& shm_dir, uid_t uid) {
  DIR* dir = ::opendir(shm_dir.c_str());
  if (dir == nullptr) return std::nullopt;
  const int lo = DomainPortBase(domain_id), hi = lo + 250;
  std::optional<ShmOwner> found;
  for (dirent* e = ::readdir(dir); e != nullptr && !found; e = ::readdir(dir)) {
    // fastrtps_port<N>, fastrtps_port<N>_el / _sl, sem.fastrtps_port<N>_mutex
    std::string name = e->d_name;
    if (name.rfind("sem.", 0) == 0) name = name.substr(4);
    if (name.rfind("fastrtps_port", 0) != 0) continue;
    const int port = std::atoi(name.c_str() + 13);
    if (port < lo || port >= hi) continue;
    struct stat st;
    if (::stat((shm_dir + "/" + e->d_name).c_str(), &st) != 0 || st.st_uid == uid) continue;
    ShmOwner owner;
    owner.uid = st.st_uid;
    owner.file = shm_dir + "/" + e->d_name;
    const passwd* pw = ::getpwuid(st.st_uid);
    owner.user = pw != nullptr ? pw->pw_name : "uid " + std::to_string(st.st_uid);
    found = owner;
  }
  ::closedir(dir);
  return found;
}

int DomainOfThisUser(int preferred, const std::string& shm_dir, uid_t uid) {
  for (int i = 0; i < 99; ++i) {
    const int d = 1 + (preferred - 1 + i) % 99;
    if (!ForeignShmOwner(d, shm_dir, uid)) return d;
  }
  return preferred;
}

// Measured on 2.9.1: with intraprocess delivery (the default), a keep-all reader whose
// history is full rejects a sample from a writer of the same process and the writer never
// resends it: the stream stalls. Endpoints of one process therefore talk over the transport
// like any others. Process-wide; set after the XML profiles are loaded so they cannot undo it.
void DisableIntraprocessDelivery() {
  namespace dds = eprosima::fastdds::dds;
  namespace xml = eprosima::fastrtps::xmlparser;
  dds::DomainParticipantFactory::get_instance()->load_profiles();
  eprosima::fastrtps::LibrarySettingsAttributes settings =
      xml::XMLProfileManager::library_settings();
  if (settings.intraprocess_delivery != eprosima::fastrtps::INTRAPROCESS_OFF) {
    settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    xml::XMLProfileManager::library_settings(settings);
  }
}

}  // namespace rgmt::bus
