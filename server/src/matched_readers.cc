#include "matched_readers.h"

#include <fastdds/rtps/common/InstanceHandle.h>

namespace adpro::server {

std::optional<ReaderMatchChange> MatchedReaders::Update(const eprosima::fastdds::dds::PublicationMatchedStatus& status) {
  if (status.current_count_change == 0) return std::nullopt;
  const ReaderMatchChange change{eprosima::fastrtps::rtps::iHandle2GUID(status.last_subscription_handle),
                                 status.current_count_change > 0};
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (change.matched) readers_.insert(change.reader);
    else readers_.erase(change.reader);
  }
  cv_.notify_all();
  return change;
}

bool MatchedReaders::Contains(const eprosima::fastrtps::rtps::GUID_t& reader) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return readers_.count(reader) > 0;
}

std::size_t MatchedReaders::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return readers_.size();
}

bool MatchedReaders::WaitFor(const eprosima::fastrtps::rtps::GUID_t& reader,
                             std::chrono::steady_clock::time_point until) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_until(lock, until, [&] { return closed_ || readers_.count(reader) > 0; });
  return readers_.count(reader) > 0;
}

void MatchedReaders::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

}  // namespace adpro::server
