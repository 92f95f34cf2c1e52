// Status and Result<T>: how bad input and failed operations cross our APIs (STYLE: Errors).
#pragma once

#include <cstdlib>
#include <iostream>
#include <string>
#include <utility>
#include <variant>

namespace hair {

enum class StatusCode { kOk, kInvalidArgument, kNotFound, kDataLoss, kIoError, kFailedPrecondition, kUnavailable, kInternal, kCancelled };

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status Ok() { return {}; }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "InvalidArgument: <message>", or "OK".
  std::string ToString() const;
  // Returns a copy whose message is "<context>: <message>".
  Status WithContext(const std::string& context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
inline Status NotFound(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status DataLoss(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
inline Status IoError(std::string m) { return {StatusCode::kIoError, std::move(m)}; }
inline Status FailedPrecondition(std::string m) { return {StatusCode::kFailedPrecondition, std::move(m)}; }
inline Status Internal(std::string m) { return {StatusCode::kInternal, std::move(m)}; }
inline Status Cancelled(std::string m) { return {StatusCode::kCancelled, std::move(m)}; }

// A value or an error Status.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : data_(std::move(value)) {}        // NOLINT: implicit by design
  Result(Status status) : data_(std::move(status)) {  // NOLINT
    if (std::get<Status>(data_).ok()) {
      std::cerr << "Result constructed from an OK status without a value\n";
      std::abort();
    }
  }
  bool ok() const { return std::holds_alternative<T>(data_); }
  const Status& status() const {
    static const Status kOk;
    return ok() ? kOk : std::get<Status>(data_);
  }
  T& value() & { return CheckedValue(); }
  const T& value() const& { return const_cast<Result*>(this)->CheckedValue(); }
  T&& value() && { return std::move(CheckedValue()); }
  T* operator->() { return &CheckedValue(); }
  const T* operator->() const { return &const_cast<Result*>(this)->CheckedValue(); }
  T& operator*() { return CheckedValue(); }
  const T& operator*() const { return const_cast<Result*>(this)->CheckedValue(); }

 private:
  T& CheckedValue() {
    if (!ok()) {
      std::cerr << "Result::value() on an error: " << std::get<Status>(data_).ToString() << "\n";
      std::abort();
    }
    return std::get<T>(data_);
  }
  std::variant<T, Status> data_;
};

}  // namespace hair

#define HAIR_CHECK(cond)                                                            \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::cerr << __FILE__ << ":" << __LINE__ << ": check failed: " #cond << "\n"; \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)

#define HAIR_RETURN_IF_ERROR(expr)               \
  do {                                           \
    ::hair::Status hair_status_ = (expr);        \
    if (!hair_status_.ok()) return hair_status_; \
  } while (0)

#define HAIR_CONCAT_INNER(a, b) a##b
#define HAIR_CONCAT(a, b) HAIR_CONCAT_INNER(a, b)
#define HAIR_ASSIGN_OR_RETURN(lhs, expr) HAIR_ASSIGN_OR_RETURN_IMPL(HAIR_CONCAT(hair_result_, __LINE__), lhs, expr)
#define HAIR_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()
