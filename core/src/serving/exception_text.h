// internal: what an exception caught with catch (...) was, for a kInternal message.
#pragma once
#include <exception>
#include <string>

namespace adpro::internal {

inline std::string ExceptionText(const std::exception_ptr& thrown) {
  try {
    std::rethrow_exception(thrown);
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "an exception that is not a std::exception";
  }
}

}  // namespace adpro::internal
