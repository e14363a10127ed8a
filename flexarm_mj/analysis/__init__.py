"""Analyses of designed schemes on the arm: rate certificates, gain rates."""
