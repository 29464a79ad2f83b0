// A structural check of one received RTPS message (one UDP datagram or shared-memory
// buffer), run before Fast DDS's own receiver parses it. Fast DDS 2.9.1, which Debian 12
// ships, mishandles some malformed DATA_FRAG submessages (a bad free: upstream PR #4145, not
// in 2.9.x), so one datagram from anyone on the network could stop a participant. The check
// follows the RTPS 2.x wire layout (OMG DDSI-RTPS 2.5, §9.4) and Fast DDS's own parsing
// (MessageReceiver): a message it accepts is one Fast DDS parses the same way, with every
// DATA / DATA_FRAG submessage consistent in itself. Everything else is reported with the
// reason, and the caller drops the whole message.
//
// What is checked:
//  * the header: at least 20 bytes, protocol "RTPS";
//  * every submessage header fits, and its length stays inside the message (length 0 means
//    "to the end of the message", except for PAD and INFO_TS);
//  * DATA and DATA_FRAG: the fixed fields fit; octetsToInlineQos is at least the standard
//    offset and stays inside the submessage; an inline QoS parameter list, when flagged, ends
//    with PID_SENTINEL inside the submessage; the serialized payload is not empty (when the
//    flags say there is one) and fits;
//  * DATA_FRAG only: fragmentStartingNum, fragmentsInSubmessage, fragmentSize and sampleSize
//    are at least 1; sampleSize is at most `max_sample_bytes`; the first fragment starts
//    inside the sample; the payload is no longer than the fragments it claims nor than the
//    rest of the sample from the first fragment on.
// With DDS Security, encrypted content travels as SEC_BODY submessages, which are only
// walked over (their plain content is parsed after decoding, from authenticated peers only);
// signed-only submessages are plain and checked like any other.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

namespace adpro::wire {

struct RtpsCheckLimits {
  // The largest sample a DATA_FRAG may announce; Fast DDS reserves the whole sample on the
  // first fragment, so this bounds what one sample can make a participant allocate.
  std::uint32_t max_sample_bytes = 32u << 20;
};

struct RtpsCheckResult {
  bool ok = true;
  std::string reason;  // empty when ok, e.g. "DATA_FRAG at byte 20: sampleSize 124 < ..."
};

RtpsCheckResult CheckRtpsMessage(const std::uint8_t* data, std::size_t size, const RtpsCheckLimits& limits = {});

}  // namespace adpro::wire
