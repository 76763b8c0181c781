// The communicator's serial fallback (parallel/communicator.hpp) and the state vectors it gives:
// without MPI initialised (this test program never starts MPI) every reduction is the identity,
// world() is the serial communicator, and StateVectors makes sphark's own vector, not an
// MPIPlusX one. The MPI path is tested through the command under mpirun (tests/cli/cli_mpi_tests.py).
#include <boost/test/unit_test.hpp>

#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphark/integrate/vectors.hpp"
#include "sphark/parallel/communicator.hpp"

using namespace sphark;

BOOST_AUTO_TEST_SUITE(communicator)

BOOST_AUTO_TEST_CASE(serial_communicator_is_the_identity) {
  const parallel::Communicator c;
  BOOST_TEST(!c.is_mpi());
  BOOST_TEST(c.rank() == 0);
  BOOST_TEST(c.size() == 1);
  BOOST_TEST(c.is_root());
  BOOST_TEST(c.min(-2.5) == -2.5);
  BOOST_TEST(c.max(3.25) == 3.25);
  BOOST_TEST(c.sum(0.1) == 0.1);
  BOOST_TEST(c.sum(7LL) == 7LL);
  std::vector<double> v{1.0, 2.0};
  c.broadcast(v);
  BOOST_TEST(v == (std::vector<double>{1.0, 2.0}));
  std::string s = "text";
  c.broadcast(s);
  BOOST_TEST(s == "text");
  double totals[3] = {0.5, -1.0, 2.0};
  c.sum(std::span<double>(totals));  // one rank: each sum is its own value
  BOOST_TEST(totals[0] == 0.5);
  BOOST_TEST(totals[1] == -1.0);
  BOOST_TEST(totals[2] == 2.0);
}

BOOST_AUTO_TEST_CASE(world_without_mpi_is_serial) {
  // The test program does not initialise MPI: world() must not start it behind its back.
  const auto w = parallel::Communicator::world();
  BOOST_TEST(!w.is_mpi());
  BOOST_TEST(w.size() == 1);
}

BOOST_AUTO_TEST_CASE(refusal_names_the_ranks_and_the_issue) {
  const std::string m = parallel::more_than_one_rank_message(4);
  BOOST_TEST(m.find("4 MPI ranks") != std::string::npos);
  BOOST_TEST(m.find("domain decomposition") != std::string::npos);
  BOOST_TEST(m.find("issue 13") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(serial_vectors_are_sphark_vectors) {
  StateVectors sv(1);
  BOOST_TEST(!sv.communicator().is_mpi());
  const std::vector<double> y{1.0, -2.0, 3.0};
  Vector v = sv.make(y);
  BOOST_TEST(is_state_vector(v.get()));
  BOOST_TEST(local_vector(v.get()) == v.get());
  BOOST_TEST(local_length(v.get()) == 3u);
  BOOST_TEST(vector_data(v.get())[1] == -2.0);
}

BOOST_AUTO_TEST_SUITE_END()
