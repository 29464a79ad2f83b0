// CheckRtpsMessage: well-formed DATA and DATA_FRAG messages (with and without inline QoS,
// several submessages, big and little endian) pass; the datagram that aborts Fast DDS 2.9.1
// and each inconsistency it guards against is refused with a reason.
#include "adpro/wire/rtps_message_check.h"

#include <cstdint>
#include <fstream>
#include <iterator>
#include <vector>

#include <gtest/gtest.h>

namespace adpro::wire {
namespace {

using Bytes = std::vector<std::uint8_t>;

void Put16(Bytes& b, std::uint16_t v, bool le) {
  if (le) b.insert(b.end(), {static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8)});
  else b.insert(b.end(), {static_cast<std::uint8_t>(v >> 8), static_cast<std::uint8_t>(v)});
}
void Put32(Bytes& b, std::uint32_t v, bool le) {
  Put16(b, static_cast<std::uint16_t>(le ? v : v >> 16), le);
  Put16(b, static_cast<std::uint16_t>(le ? v >> 16 : v), le);
}

Bytes Header() {
  Bytes b = {'R', 'T', 'P', 'S', 2, 3, 0x01, 0x0f};
  for (int i = 0; i < 12; ++i) b.push_back(static_cast<std::uint8_t>(0x10 + i));
  return b;
}

void Submessage(Bytes& message, std::uint8_t id, std::uint8_t flags, const Bytes& body, bool zero_length = false) {
  const bool le = (flags & 1) != 0;
  message.push_back(id);
  message.push_back(flags);
  Put16(message, zero_length ? 0 : static_cast<std::uint16_t>(body.size()), le);
  message.insert(message.end(), body.begin(), body.end());
}

Bytes InlineQos(bool le) {
  Bytes q;
  Put16(q, 0x0070, le);  // PID_KEY_HASH
  Put16(q, 16, le);
  q.insert(q.end(), 16, 0xab);
  Put16(q, 0x0001, le);  // PID_SENTINEL
  Put16(q, 0, le);
  return q;
}

Bytes DataBody(bool le, bool inline_qos, std::size_t payload_bytes) {
  Bytes b;
  Put16(b, 0, le);   // extraFlags
  Put16(b, 16, le);  // octetsToInlineQos
  b.insert(b.end(), {0, 0, 0x12, 0x04, 0, 0, 0x12, 0x03});  // readerId, writerId
  Put32(b, 0, le);
  Put32(b, 7, le);  // writerSN
  if (inline_qos) {
    const Bytes q = InlineQos(le);
    b.insert(b.end(), q.begin(), q.end());
  }
  b.insert(b.end(), {0x00, 0x01, 0x00, 0x00});  // CDR_LE encapsulation
  b.insert(b.end(), payload_bytes, 0x5a);
  return b;
}

struct Frag {
  std::uint32_t first = 1;
  std::uint16_t count = 1;
  std::uint16_t size = 1024;
  std::uint32_t sample = 3000;
  std::int16_t octets_to_inline_qos = 28;
};

Bytes DataFragBody(bool le, bool inline_qos, std::size_t payload_bytes, const Frag& f) {
  Bytes b;
  Put16(b, 0, le);
  Put16(b, static_cast<std::uint16_t>(f.octets_to_inline_qos), le);
  b.insert(b.end(), {0, 0, 0x12, 0x04, 0, 0, 0x12, 0x03});
  Put32(b, 0, le);
  Put32(b, 9, le);
  Put32(b, f.first, le);
  Put16(b, f.count, le);
  Put16(b, f.size, le);
  Put32(b, f.sample, le);
  if (inline_qos) {
    const Bytes q = InlineQos(le);
    b.insert(b.end(), q.begin(), q.end());
  }
  b.insert(b.end(), payload_bytes, 0x5a);
  return b;
}

Bytes InfoTs(bool le) {
  Bytes b;
  Put32(b, 1700000000, le);
  Put32(b, 0, le);
  return b;
}

RtpsCheckResult Check(const Bytes& b, RtpsCheckLimits limits = {}) { return CheckRtpsMessage(b.data(), b.size(), limits); }

TEST(RtpsMessageCheckTest, WellFormedDataAndDataFragPass) {
  for (bool le : {true, false}) {
    const std::uint8_t e = le ? 1 : 0;
    Bytes m = Header();
    Submessage(m, 0x09, e, InfoTs(le));
    Submessage(m, 0x15, e | 0x04, DataBody(le, false, 100));
    Submessage(m, 0x15, e | 0x06, DataBody(le, true, 40));
    EXPECT_TRUE(Check(m).ok) << Check(m).reason;

    Bytes f = Header();
    Submessage(f, 0x09, e, InfoTs(le));
    Submessage(f, 0x16, e, DataFragBody(le, false, 1024, {}));
    EXPECT_TRUE(Check(f).ok) << Check(f).reason;
    Bytes last = Header();  // the last fragment: shorter, length 0 = to the end
    Frag third;
    third.first = 3;
    Submessage(last, 0x16, e | 0x02, DataFragBody(le, true, 3000 - 2048, third), /*zero_length=*/true);
    EXPECT_TRUE(Check(last).ok) << Check(last).reason;
  }
  Bytes heartbeat_only = Header();
  Submessage(heartbeat_only, 0x07, 0x01, Bytes(28, 0));
  EXPECT_TRUE(Check(heartbeat_only).ok);
  EXPECT_TRUE(Check(Header()).ok);  // a header alone is harmless
}

TEST(RtpsMessageCheckTest, TheDatagramThatAbortsFastDds291IsRefused) {
  std::ifstream in(std::string(ADPRO_TEST_DATA_DIR) + "/rtps/datafrag_bad_free.bin", std::ios::binary);
  ASSERT_TRUE(in);
  const Bytes bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(bytes.size(), 2211u);
  const RtpsCheckResult r = Check(bytes);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("DATA_FRAG"), std::string::npos) << r.reason;
}

TEST(RtpsMessageCheckTest, EachInconsistencyIsRefusedWithItsReason) {
  auto frag_message = [](const Frag& f, std::size_t payload, bool inline_qos = false) {
    Bytes m = Header();
    Submessage(m, 0x16, 0x01 | (inline_qos ? 0x02 : 0), DataFragBody(true, inline_qos, payload, f));
    return m;
  };
  struct Case {
    const char* name;
    Bytes message;
    const char* reason;
  };
  Frag zero_first;
  zero_first.first = 0;
  Frag past_sample;
  past_sample.first = 4;  // starts at 3072 of 3000
  Frag small_sample;  // the repro's shape: sampleSize below one fragment, payload beyond it
  small_sample.sample = 124;
  small_sample.size = 1714;
  Frag huge;
  huge.sample = 1u << 30;
  Frag short_offset;
  short_offset.octets_to_inline_qos = 16;
  Frag far_offset;
  far_offset.octets_to_inline_qos = 4000;
  Bytes truncated_header = Header();
  truncated_header.resize(19);
  Bytes not_rtps = Header();
  not_rtps[3] = 'X';
  Bytes past_end = Header();
  Submessage(past_end, 0x15, 0x05, DataBody(true, false, 10));
  past_end.resize(past_end.size() - 4);
  Bytes cut_submessage_header = Header();
  cut_submessage_header.insert(cut_submessage_header.end(), {0x15, 0x05});
  Bytes empty_payload = Header();
  Submessage(empty_payload, 0x15, 0x05, DataBody(true, false, 0));
  empty_payload.resize(empty_payload.size() - 4);  // drop the encapsulation too
  empty_payload[21 + 1] = 20;                       // submessage length = fixed fields only
  empty_payload[21 + 2] = 0;
  Bytes no_sentinel = Header();
  {
    Bytes body = DataBody(true, false, 0);
    body.resize(20);
    Put16(body, 0x0070, true);
    Put16(body, 4, true);
    body.insert(body.end(), 4, 0);
    Submessage(no_sentinel, 0x15, 0x07, body);
  }
  const std::vector<Case> cases = {
      {"short header", truncated_header, "shorter than the 20-byte"},
      {"not RTPS", not_rtps, "no RTPS protocol id"},
      {"submessage past the end", past_end, "runs past the message"},
      {"cut submessage header", cut_submessage_header, "cut off"},
      {"empty DATA payload", empty_payload, "empty serialized payload"},
      {"inline QoS without sentinel", no_sentinel, "PID_SENTINEL"},
      {"fragment number 0", frag_message(zero_first, 1024), "at least 1"},
      {"fragment past the sample", frag_message(past_sample, 100), "past sampleSize"},
      {"payload beyond sampleSize", frag_message(small_sample, 2163, true), "payload bytes exceed"},
      {"payload beyond its fragments", frag_message(Frag{}, 2048), "payload bytes exceed"},
      {"sample over the limit", frag_message(huge, 1024), "exceeds the limit"},
      {"octetsToInlineQos too small", frag_message(short_offset, 1024, true), "octetsToInlineQos 16 < 28"},
      {"octetsToInlineQos past the submessage", frag_message(far_offset, 1024), "points past"},
  };
  for (const Case& c : cases) {
    const RtpsCheckResult r = Check(c.message);
    EXPECT_FALSE(r.ok) << c.name;
    EXPECT_NE(r.reason.find(c.reason), std::string::npos) << c.name << ": " << r.reason;
  }
}

TEST(RtpsMessageCheckTest, TheSampleLimitIsConfigurable) {
  Bytes m = Header();
  Submessage(m, 0x16, 0x01, DataFragBody(true, false, 1024, {}));
  EXPECT_TRUE(Check(m, {4096}).ok);
  EXPECT_FALSE(Check(m, {2999}).ok);
}

}  // namespace
}  // namespace adpro::wire
