// Builds without CUDA: the device snapshot type exists (so code that names it links), but none can
// be made.
#include "gmapp/core/error.hpp"
#include "gmapp/world/device_snapshot.hpp"

namespace gmapp::world {

struct DeviceSnapshot::Impl {};

DeviceSnapshot::DeviceSnapshot(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DeviceSnapshot::~DeviceSnapshot() = default;
std::size_t DeviceSnapshot::size() const { return 0; }
bool DeviceSnapshot::has_neighbours() const { return false; }
std::uint64_t DeviceSnapshot::id() const { return 0; }
DeviceSnapshotCopy DeviceSnapshot::download() const { return {}; }

DeviceSnapshotPtr make_device_snapshot(const SphereWorld&, const SnapshotOptions&) {
  throw Error("device snapshot: gmapp was built without CUDA (GMAPP_WITH_CUDA=OFF)");
}

}  // namespace gmapp::world
