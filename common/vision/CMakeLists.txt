# Vision helpers the algorithm folders share: face detection with an OpenCV cascade. OpenCV stays
# in the .cc file; the header takes plain data.
hair_library(vision
  SOURCES faces.cc
  PUBLIC_LINK hair::core
  PRIVATE_LINK hair::opencv)
