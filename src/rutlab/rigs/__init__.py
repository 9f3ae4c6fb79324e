"""Test rigs: soil-bin preparation, tire test protocol, triaxial and angle-of-repose tests."""
