// Limits of the wire protocol that both processes enforce (sai-host's gateway validates them,
// sai-rt re-checks them and sizes its fixed buffers by them): defined here once. Header-only and
// free of protobuf, so RT code may size arrays by them.
#pragma once

namespace sai::proto {

// Obstacles per ObstacleSet message (sai-rt's ObstacleSet holds exactly this many).
inline constexpr int kMaxObstaclesPerSet = 32;

}  // namespace sai::proto
