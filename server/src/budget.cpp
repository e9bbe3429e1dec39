#include "uvbrush/server/budget.h"

#include <unistd.h>

#include <algorithm>
#include <nlohmann/json.hpp>

namespace uvbrush::server {

MemoryBudget::Hold& MemoryBudget::Hold::operator=(Hold&& o) noexcept {
  if (this != &o) {
    release();
    budget_ = o.budget_, bytes_ = o.bytes_, resident_ = o.resident_;
    o.budget_ = nullptr, o.bytes_ = 0;
  }
  return *this;
}

void MemoryBudget::Hold::release() {
  if (budget_ && bytes_) {
    if (resident_) budget_->resident_.fetch_sub(bytes_);  // first: never a false "can never fit"
    budget_->used_.fetch_sub(bytes_);
  }
  budget_ = nullptr, bytes_ = 0;
}

MemoryBudget::Hold MemoryBudget::Hold::take(std::size_t n) {
  Hold h;
  if (!budget_) return h;
  h.budget_ = budget_;
  h.bytes_ = std::min(n, bytes_);
  h.resident_ = true;
  bytes_ -= h.bytes_;
  if (!resident_) budget_->resident_.fetch_add(h.bytes_);
  return h;
}

MemoryBudget::MemoryBudget(std::size_t limit) : limit_(limit) {
  if (limit_ == 0) {
    const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
    limit_ = pages > 0 && page > 0 ? static_cast<std::size_t>(pages) * static_cast<std::size_t>(page) / 2 : std::size_t(4) << 30;
  }
}

MemoryBudget::Hold MemoryBudget::try_reserve(std::size_t bytes, const std::string& what, int* status, std::string* why,
                                              bool resident, std::size_t replacing) {
  auto mb = [](std::size_t b) { return std::to_string((b + (1u << 20) - 1) >> 20) + " MB"; };
  Hold h;
  if (bytes > limit_) {
    *status = 413;
    *why = what + " needs about " + mb(bytes) + ", more than the server's memory budget of " + mb(limit_);
    return h;
  }
  if (const std::size_t kept = resident_.load() - std::min(replacing, resident_.load()); bytes + kept > limit_) {  // waiting would not help
    *status = 413;
    *why = what + " needs about " + mb(bytes) + "; the open tabs keep " + mb(kept) + " of the " + mb(limit_) +
           " memory budget: close a tab or give the server a larger budget";
    return h;
  }
  std::size_t used = used_.load();
  do {
    if (used - std::min(used, replacing) + bytes > limit_) {
      *status = 429;
      *why = "server busy: " + what + " needs about " + mb(bytes) + " and " + mb(used) + " of the " + mb(limit_) +
             " memory budget are in use; try again shortly";
      return h;
    }
  } while (!used_.compare_exchange_weak(used, used + bytes));
  std::size_t peak = peak_.load();
  while (used + bytes > peak && !peak_.compare_exchange_weak(peak, used + bytes)) {
  }
  h.budget_ = this;
  h.bytes_ = bytes;
  h.resident_ = resident;
  if (resident) resident_.fetch_add(bytes);
  return h;
}

namespace {
constexpr std::size_t kValue = sizeof(nlohmann::json), kNode = 64, kContainer = 48;
}  // namespace

std::size_t json_peak_bytes(const std::string& text) {
  // sizeof(nlohmann::json) per value; a std::map node with its key per object member; a vector
  // (with its growth slack) per array; a heap string beyond the small-string buffer.
  struct Counter : nlohmann::json_sax<nlohmann::json> {
    std::size_t bytes = 0;
    // Measured: a 2 MB selection of 1M ids took ~60 MB in the server (the DOM with its vector
    // growth, the callback parser's stacks, the ids taken out): 4 values' worth per number.
    bool null() override { return bytes += 4 * kValue, true; }
    bool boolean(bool) override { return bytes += 4 * kValue, true; }
    bool number_integer(number_integer_t) override { return bytes += 4 * kValue, true; }
    bool number_unsigned(number_unsigned_t) override { return bytes += 4 * kValue, true; }
    bool number_float(number_float_t, const string_t&) override { return bytes += 4 * kValue, true; }
    bool string(string_t& s) override { return bytes += 4 * kValue + 32 + s.size(), true; }
    bool binary(binary_t& b) override { return bytes += kValue + kContainer + b.size(), true; }
    bool start_object(std::size_t) override { return bytes += 4 * kValue + kContainer, true; }
    bool key(string_t& s) override { return bytes += kNode + 32 + s.size(), true; }
    bool end_object() override { return true; }
    bool start_array(std::size_t) override { return bytes += 4 * kValue + kContainer, true; }
    bool end_array() override { return true; }
    bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }
  } counter;
  const bool ok = nlohmann::json::sax_parse(text, &counter, nlohmann::json::input_format_t::json, false);
  return ok ? counter.bytes + text.size() : text.size();
}

}  // namespace uvbrush::server
