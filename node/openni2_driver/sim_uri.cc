#include "node/openni2_driver/sim_uri.h"

#include <cstdlib>
#include <sstream>

namespace hair::node {

std::string SimStationUri::ToString() const {
  std::ostringstream s;
  s << kSimUriScheme << "station/" << station_id << "?stations=" << num_stations << "&rig_seed=" << rig_seed << "&seed=" << seed
    << "&strands=" << strands << "&style=" << style << "&fps=" << fps;
  if (scene != "person") s << "&scene=" << scene;
  if (!head.empty()) s << "&head=" << head;
  if (!world.empty()) s << "&world=" << world;
  return s.str();
}

Result<SimStationUri> ParseSimStationUri(const std::string& uri) {
  const std::string scheme = kSimUriScheme;
  const std::string expect = "expected hairsim://station/N[?key=value&...]";
  if (uri.rfind(scheme + "station/", 0) != 0) return InvalidArgument("'" + uri + "' is not a simulated station URI; " + expect);
  SimStationUri r;
  std::string rest = uri.substr(scheme.size() + 8);
  std::string query;
  if (auto q = rest.find('?'); q != std::string::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  char* end = nullptr;
  long id = std::strtol(rest.c_str(), &end, 10);
  if (rest.empty() || *end != '\0' || id < 1 || id > 8) return InvalidArgument("'" + uri + "': the station number must be 1..8; " + expect);
  r.station_id = int(id);
  std::istringstream qs(query);
  std::string kv;
  while (std::getline(qs, kv, '&')) {
    if (kv.empty()) continue;
    auto eq = kv.find('=');
    if (eq == std::string::npos) return InvalidArgument("'" + uri + "': query item '" + kv + "' has no '='");
    std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    char* e = nullptr;
    auto number = [&](double lo, double hi) -> Result<double> {
      double x = std::strtod(v.c_str(), &e);
      if (v.empty() || *e != '\0' || x < lo || x > hi)
        return InvalidArgument("'" + uri + "': " + k + "=" + v + " must be a number in " + std::to_string(lo) + ".." + std::to_string(hi));
      return x;
    };
    if (k == "stations") {
      HAIR_ASSIGN_OR_RETURN(double x, number(1, 8));
      r.num_stations = int(x);
    } else if (k == "rig_seed") {
      HAIR_ASSIGN_OR_RETURN(double x, number(0, 1e18));
      r.rig_seed = uint64_t(x);
    } else if (k == "seed") {
      HAIR_ASSIGN_OR_RETURN(double x, number(0, 1e18));
      r.seed = uint64_t(x);
    } else if (k == "strands") {
      HAIR_ASSIGN_OR_RETURN(double x, number(0, 200000));
      r.strands = int(x);
    } else if (k == "fps") {
      HAIR_ASSIGN_OR_RETURN(r.fps, number(1, 120));
    } else if (k == "style")
      r.style = v;
    else if (k == "scene") {
      if (v != "person" && v != "wig") return InvalidArgument("'" + uri + "': scene=" + v + " must be person or wig");
      r.scene = v;
    } else if (k == "head")
      r.head = v;
    else if (k == "world")
      r.world = v;
    else
      return InvalidArgument("'" + uri + "': unknown key '" + k + "'; known: stations, rig_seed, seed, strands, style, fps, scene, head, world");
  }
  if (r.station_id > r.num_stations)
    return InvalidArgument("'" + uri + "': station " + std::to_string(r.station_id) + " of only " + std::to_string(r.num_stations));
  return r;
}

}  // namespace hair::node
