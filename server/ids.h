#pragma once
// Identifiers and hashes that need no crypto library.
#include <cstdint>
#include <string>
#include <string_view>

namespace otquad::server {

// 128 random bits from the OS (std::random_device reads /dev/urandom on Linux), 32 lower-case hex
// digits. Job ids are unguessable so they can double as capability-like handles.
std::string random_id128();

// True for exactly 32 lower-case hex digits: the only job-id form ever turned into a path.
bool is_valid_job_id(std::string_view id);

// FNV-1a 64 (hand-written: no hash library in the dependency set; used only to compare
// idempotent payloads and to name API-key owners, never for security decisions).
std::uint64_t fnv1a64(std::string_view data, std::uint64_t seed = 0xcbf29ce484222325ull);
std::string hex64(std::uint64_t value);

}  // namespace otquad::server
