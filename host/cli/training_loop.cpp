#include "host/cli/training_loop.hpp"

#include <algorithm>
#include <stdexcept>

namespace gladius::cli {

void run_training_loop(Trainer& trainer, std::int64_t until,
                       const std::vector<std::int64_t>& stop_every,
                       const std::function<void(std::int64_t chunk)>& at_stop) {
  for (std::int64_t every : stop_every) {
    if (every < 1) throw std::invalid_argument("a training loop period must be at least 1");
  }
  while (trainer.iteration() < until) {
    std::int64_t stop = until;
    for (std::int64_t every : stop_every) {
      stop = std::min(stop, (trainer.iteration() / every + 1) * every);
    }
    const std::int64_t chunk = stop - trainer.iteration();
    trainer.train(chunk);
    at_stop(chunk);
  }
}

}  // namespace gladius::cli
