// Status: what a call in the control loop returns instead of throwing.
#pragma once

#include <string>
#include <utility>

namespace mimic {

class Status {
 public:
  enum class Code {
    kOk,           // the call did its work
    kEndOfStream,  // a finite source is exhausted (end of a video file, last demo frame)
    kTimeout,      // a device did not answer within its deadline; the caller may retry
    kError,        // the call failed; message() says why
  };

  Status() = default;
  static Status Ok() { return Status(); }
  static Status EndOfStream(std::string message = "end of stream") {
    return Status(Code::kEndOfStream, std::move(message));
  }
  static Status Timeout(std::string message) { return Status(Code::kTimeout, std::move(message)); }
  static Status Failure(std::string message) { return Status(Code::kError, std::move(message)); }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }

 private:
  Status(Code code, std::string message) : code_(code), message_(std::move(message)) {}
  Code code_ = Code::kOk;
  std::string message_;
};

const char* ToString(Status::Code code);

}  // namespace mimic
