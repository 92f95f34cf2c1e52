// The calibration stages' inputs from disk: chessboard views detected in image files and in
// calibration sessions (DESIGN §5), handed to server/calib as plain data.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "server/calib/board_views.h"
#include "server/calib/rig.h"

namespace hair::pipeline {

// Reads an image file (PNG, JPEG) as grey and finds the board in it; a file that cannot be read
// is a view with that problem, so that reports name it beside the others.
calib::BoardView DetectBoardInFile(const std::string& path, const calib::BoardSpec& board,
                                   calib::DetectorOrder order = calib::DetectorOrder::kClassicFirst);

// Session folders, or folders of sessions (their calibration sessions), in order.
Result<std::vector<std::filesystem::path>> CalibrationSessions(const std::vector<std::string>& folders);

// Every station's IR, Kinect RGB and DSLR images of the sessions, with the board found in each,
// the depth around every board an IR camera saw, and each station's factory DSLR intrinsics. A
// hair session among them is an error. Images are searched on `threads` threads; `progress`, if
// set, hears (images done, images in all) from those threads and cancels the search by
// returning false.
Result<calib::RigObservations> LoadRigObservations(const std::vector<std::filesystem::path>& sessions, const calib::BoardSpec& board, int threads = 2,
                                                   const std::function<bool(size_t done, size_t total)>& progress = {});

}  // namespace hair::pipeline
