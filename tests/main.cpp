// Boost.Test entry point; every tests/test_NAME.cpp is one suite, run by CTest as "NAME".
#define BOOST_TEST_MODULE sphark
#include <boost/test/unit_test.hpp>
