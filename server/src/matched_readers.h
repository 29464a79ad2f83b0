// The reply readers a reply writer is matched with, shared by the services that answer
// requests. A reply addressed to a client's reader (related_sample_identity) must not be
// written before that reader matched: Fast DDS does not deliver a sample to a reader it
// does not know yet, and rmw_fastrtps waits for the match the same way. Thread-safe: the
// writer's listener updates it, the reply threads read or wait on it.
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <set>

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/rtps/common/Guid.h>

namespace adpro::server {

struct ReaderMatchChange {
  eprosima::fastrtps::rtps::GUID_t reader;
  bool matched = false;  // false: the reader went away
};

class MatchedReaders {
 public:
  // From the writer's on_publication_matched; nothing when the count did not change.
  std::optional<ReaderMatchChange> Update(const eprosima::fastdds::dds::PublicationMatchedStatus& status);
  bool Contains(const eprosima::fastrtps::rtps::GUID_t& reader) const;
  std::size_t size() const;
  // Waits until `reader` matched (true), or Close() or `until` came first (false).
  bool WaitFor(const eprosima::fastrtps::rtps::GUID_t& reader, std::chrono::steady_clock::time_point until);
  // Wakes every waiter; later waits return at once.
  void Close();

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::set<eprosima::fastrtps::rtps::GUID_t> readers_;
  bool closed_ = false;
};

}  // namespace adpro::server
