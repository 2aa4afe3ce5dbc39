"""outputs/recording"""
