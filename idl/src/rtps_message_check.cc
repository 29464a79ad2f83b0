#include "adpro/wire/rtps_message_check.h"

#include <fmt/format.h>

namespace adpro::wire {
namespace {

// Submessage ids and constants of DDSI-RTPS 2.5 §9.4.5 (the values Fast DDS uses).
constexpr std::uint8_t kPad = 0x01;
constexpr std::uint8_t kInfoTs = 0x09;
constexpr std::uint8_t kData = 0x15;
constexpr std::uint8_t kDataFrag = 0x16;
constexpr std::uint16_t kPidSentinel = 0x0001;
constexpr std::size_t kHeaderBytes = 20;
// octetsToInlineQos as written by a conforming writer: the fixed fields after it.
constexpr std::int32_t kDataOctetsToInlineQos = 16;
constexpr std::int32_t kDataFragOctetsToInlineQos = 28;

class Reader {
 public:
  Reader(const std::uint8_t* data, bool little_endian) : data_(data), little_(little_endian) {}
  std::uint16_t U16(std::size_t at) const {
    return little_ ? static_cast<std::uint16_t>(data_[at] | data_[at + 1] << 8)
                   : static_cast<std::uint16_t>(data_[at] << 8 | data_[at + 1]);
  }
  std::uint32_t U32(std::size_t at) const {
    const std::uint32_t b0 = data_[at], b1 = data_[at + 1], b2 = data_[at + 2], b3 = data_[at + 3];
    return little_ ? (b0 | b1 << 8 | b2 << 16 | b3 << 24) : (b3 | b2 << 8 | b1 << 16 | b0 << 24);
  }

 private:
  const std::uint8_t* data_;
  bool little_;
};

RtpsCheckResult Bad(std::string reason) { return {false, std::move(reason)}; }

// The body of a DATA or DATA_FRAG submessage: [begin, end) after its 4-byte header.
RtpsCheckResult CheckDataSubmessage(const std::uint8_t* message, std::size_t begin, std::size_t end,
                                    std::uint8_t id, std::uint8_t flags, const RtpsCheckLimits& limits) {
  const bool frag = id == kDataFrag;
  const char* name = frag ? "DATA_FRAG" : "DATA";
  const std::size_t at = begin - 4;
  const Reader r(message, (flags & 0x01) != 0);
  const bool inline_qos = (flags & 0x02) != 0;
  // DATA: D (bit 2) = data, K (bit 3) = key; DATA_FRAG: K (bit 2) = key. Both carry a payload.
  const bool has_payload = frag || (flags & 0x0c) != 0;
  const std::size_t fixed = frag ? 32 : 20;  // extraFlags .. sampleSize / writerSN
  if (end - begin < fixed) {
    return Bad(fmt::format("{} at byte {}: {} bytes, shorter than its {} fixed bytes", name, at, end - begin, fixed));
  }
  const auto octets_to_inline_qos = static_cast<std::int16_t>(r.U16(begin + 2));
  const std::int32_t standard = frag ? kDataFragOctetsToInlineQos : kDataOctetsToInlineQos;
  if (octets_to_inline_qos < standard) {
    return Bad(fmt::format("{} at byte {}: octetsToInlineQos {} < {}", name, at, octets_to_inline_qos, standard));
  }
  std::size_t pos = begin + 4 + static_cast<std::size_t>(octets_to_inline_qos);
  if (pos > end) {
    return Bad(fmt::format("{} at byte {}: octetsToInlineQos {} points past the submessage ({} bytes)", name, at,
                           octets_to_inline_qos, end - begin));
  }
  if (inline_qos) {
    bool sentinel = false;
    while (pos + 4 <= end) {
      const std::uint16_t pid = r.U16(pos);
      const std::uint16_t length = r.U16(pos + 2);
      pos += 4;
      if (pid == kPidSentinel) {
        sentinel = true;
        break;
      }
      if (length > end - pos) {
        return Bad(fmt::format("{} at byte {}: inline QoS parameter 0x{:04x} of {} bytes runs past the submessage",
                               name, at, pid, length));
      }
      pos += length;
    }
    if (!sentinel) return Bad(fmt::format("{} at byte {}: inline QoS without PID_SENTINEL", name, at));
  }
  const std::size_t payload = end - pos;
  if (has_payload && payload == 0) return Bad(fmt::format("{} at byte {}: empty serialized payload", name, at));
  if (!frag) return {};

  const std::uint32_t first_fragment = r.U32(begin + 20);
  const std::uint16_t fragments = r.U16(begin + 24);
  const std::uint16_t fragment_size = r.U16(begin + 26);
  const std::uint32_t sample_size = r.U32(begin + 28);
  if (first_fragment == 0 || fragments == 0 || fragment_size == 0 || sample_size == 0) {
    return Bad(fmt::format("DATA_FRAG at byte {}: fragmentStartingNum {}, fragmentsInSubmessage {}, fragmentSize {}, "
                           "sampleSize {}: each must be at least 1",
                           at, first_fragment, fragments, fragment_size, sample_size));
  }
  if (sample_size > limits.max_sample_bytes) {
    return Bad(fmt::format("DATA_FRAG at byte {}: sampleSize {} exceeds the limit of {} bytes", at, sample_size,
                           limits.max_sample_bytes));
  }
  const std::uint64_t offset = std::uint64_t{first_fragment - 1} * fragment_size;
  if (offset >= sample_size) {
    return Bad(fmt::format("DATA_FRAG at byte {}: fragment {} of {} bytes starts at {}, past sampleSize {}", at,
                           first_fragment, fragment_size, offset, sample_size));
  }
  const std::uint64_t claimed = std::uint64_t{fragments} * fragment_size;
  if (payload > claimed || payload > sample_size - offset) {
    return Bad(fmt::format("DATA_FRAG at byte {}: {} payload bytes exceed {} fragments of {} bytes or the {} bytes "
                           "left of sampleSize {}",
                           at, payload, fragments, fragment_size, sample_size - offset, sample_size));
  }
  return {};
}

}  // namespace

RtpsCheckResult CheckRtpsMessage(const std::uint8_t* data, std::size_t size, const RtpsCheckLimits& limits) {
  if (size < kHeaderBytes) return Bad(fmt::format("{} bytes, shorter than the 20-byte RTPS header", size));
  if (data[0] != 'R' || data[1] != 'T' || data[2] != 'P' || data[3] != 'S') return Bad("no RTPS protocol id");
  std::size_t pos = kHeaderBytes;
  while (pos < size) {
    if (size - pos < 4) return Bad(fmt::format("submessage header at byte {} cut off", pos));
    const std::uint8_t id = data[pos];
    const std::uint8_t flags = data[pos + 1];
    const std::uint16_t length = Reader(data, (flags & 0x01) != 0).U16(pos + 2);
    const std::size_t begin = pos + 4;
    if (length > size - begin) {
      return Bad(fmt::format("submessage 0x{:02x} at byte {}: length {} runs past the message ({} bytes)", id, pos,
                             length, size));
    }
    const bool last = length == 0 && id != kPad && id != kInfoTs;
    const std::size_t end = last ? size : begin + length;
    if (id == kData || id == kDataFrag) {
      if (RtpsCheckResult r = CheckDataSubmessage(data, begin, end, id, flags, limits); !r.ok) return r;
    }
    if (last) break;
    pos = begin + ((std::size_t{length} + 3) & ~std::size_t{3});
  }
  return {};
}

}  // namespace adpro::wire
