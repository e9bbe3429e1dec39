#pragma once

// The server's memory budget (README "Threat model"): request bodies, upload and JSON parsing,
// resident session meshes and jobs each hold a reservation of their estimated peak memory while
// they live. A reservation that does not fit is refused before the memory is spent: 413 when it
// alone exceeds the budget, 429 while others hold the memory.

#include <atomic>
#include <cstddef>
#include <string>

namespace uvbrush::server {

// Estimates of peak memory, measured on this project's code (README "Threat model" has the runs):
inline constexpr std::size_t kParseBytesPerUploadByte = 4;   ///< readers: 2.8-4.8x the file (uvbrush-bench io), the file (the body, reserved apart) included
inline constexpr std::size_t kSessionBytesPerFace = 1600;    ///< a tab's mesh, Project, maps and spring preview (250k faces: 1.5 KB/face)
inline constexpr std::size_t kMapJobBytesPerFace = 3328;     ///< a map job over its session (250k faces: 2.4 KB/face before the Yoshizawa polish; its Newton system, allocated after the reweighting's factorisation is freed, adds 0.77 KB/face: a 125k-face torus 390 -> 486 MB); twice with avoid_edges (Project::map may try alternatives)
inline constexpr std::size_t kAssistJobBytesPerFace = 3584;  ///< an assist job: the descent's Newton system and its LU factors (armadillo 1.7 KB/face, face.obj 2.3 KB/face over its 1 KB sweeps)
inline constexpr std::size_t kRemeshJobBytesPerFace = 1024;  ///< a remesh job per output face (513^2: 0.86 KB/face)
inline constexpr std::size_t kRemeshKeptBytesPerFace = 640;  ///< a remesh kept by its session (513^2: 0.6 KB/face)

class MemoryBudget {
 public:
  /// A reservation; releases its bytes when destroyed. Movable, not copyable.
  class Hold {
   public:
    Hold() = default;
    Hold(Hold&& o) noexcept : budget_(o.budget_), bytes_(o.bytes_), resident_(o.resident_) { o.budget_ = nullptr, o.bytes_ = 0; }
    Hold& operator=(Hold&& o) noexcept;
    Hold(const Hold&) = delete;
    Hold& operator=(const Hold&) = delete;
    ~Hold() { release(); }
    std::size_t bytes() const { return bytes_; }
    void release();
    /// Moves `n` of this hold's bytes (at most all of them) into a new resident hold, without a
    /// check: what a finished job leaves in its session.
    Hold take(std::size_t n);

   private:
    friend class MemoryBudget;
    MemoryBudget* budget_ = nullptr;
    std::size_t bytes_ = 0;
    bool resident_ = false;
  };

  /// limit 0 = half of the machine's physical memory.
  explicit MemoryBudget(std::size_t limit);

  /// Reserves `bytes` for `what`, or returns an empty hold and sets `status` and `why`: 413 when
  /// it can never fit (more than the budget less what tabs keep resident), 429 while requests and
  /// jobs hold the rest. `resident`: held by a tab for as long as it lives (its mesh, its remeshes).
  /// `replacing`: bytes of resident holds the caller is about to release in exchange (a tab's old
  /// mesh when it loads another): they do not count against it.
  Hold try_reserve(std::size_t bytes, const std::string& what, int* status, std::string* why, bool resident = false,
                   std::size_t replacing = 0);

  std::size_t limit() const { return limit_; }
  std::size_t in_use() const { return used_.load(); }
  std::size_t resident() const { return resident_.load(); }
  std::size_t peak() const { return peak_.load(); }

 private:
  std::size_t limit_;
  std::atomic<std::size_t> used_{0}, resident_{0}, peak_{0};
};

/// Peak memory nlohmann::json takes to hold `text` parsed (a counting SAX pass, no allocation
/// per value): 16 bytes per value, more per object member, array and string. A malformed text
/// returns its size (the parse that follows refuses it).
std::size_t json_peak_bytes(const std::string& text);

}  // namespace uvbrush::server
