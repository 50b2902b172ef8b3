"""proact.analysis"""
